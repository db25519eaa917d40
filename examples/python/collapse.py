#!/usr/bin/env python3
"""A column of rods prepared, settled and collapsed entirely from Python, with f(t) drawn by
matplotlib (docs/python.md walks through it).

    PYTHONPATH=build/python /usr/bin/python3 examples/python/collapse.py --out runs/py-collapse

The defaults are the reduced column of the CLI's default job (l = 10, mu = 0.1, N = 1400,
phi0 = 0.4, a = 1; L_x = 31 d > 3 l): a few minutes on 2 cores.
"""
import argparse
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import rodpile  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="runs/py-collapse", help="run directory")
    ap.add_argument("--rods", type=int, default=1400)
    ap.add_argument("--length", type=float, default=10.0, help="backbone length l [d]")
    ap.add_argument("--phi0", type=float, default=0.4, help="initial volume fraction")
    ap.add_argument("--mu", type=float, default=0.1, help="rod-rod friction coefficient")
    ap.add_argument("--settle", type=float, default=2000.0, help="settle t_max [tau] (it ends at rest before)")
    ap.add_argument("--collapse", type=float, default=1500.0, help="collapse t_max [tau]")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--overwrite", action="store_true", help="replace an earlier run in --out")
    a = ap.parse_args()

    # The same keys as a TOML file (docs/config.md); validated as `rodpile run` validates them.
    cfg = rodpile.Config.from_dict({
        "run": {"name": "py-collapse", "seed": 1},
        "system": {"rods": a.rods, "length": a.length, "phi0": a.phi0, "aspect": 1.0},
        "contact": {"mu": a.mu},
        "settle": {"t_max": a.settle},
        "collapse": {"t_max": a.collapse, "nout_interval": 10.0},
        "output": {"thermo_interval": 10.0, "dump_interval": 250.0},
    })

    def progress(p):  # every thermo row (10 tau here) and every stage's end
        if p["stage_done"] or int(round(p["stage_time"])) % 250 == 0:
            print(f"[{p['stage']}] t = {p['stage_time']:7.1f} / {p['t_max']:.0f}  KE/N = {p['ke_per_rod']:.2e}  "
                  f"contacts = {p['contacts']}", flush=True)

    with rodpile.Job(cfg, a.out, threads=a.threads, overwrite=a.overwrite, progress=progress) as job:
        job.run(stage="settle")  # prepare and settle
        st = job.state()
        z = st.positions[:, 2]
        print(f"settled: {st.n} rods, column height {z.max() - z.min():.1f} d, "
              f"order parameter {rodpile.orientation(st)['order_parameter']:.3f}")
        summary = job.run()  # the collapse

    run = rodpile.Run(a.out)
    nout = run.nout
    collapse = run.stage("collapse")
    print(f"collapse: f = {collapse['f']:.4f} ({collapse['n_out']} rods left the box), "
          f"run-out {collapse['runout']:.1f} d; status {summary['status']}")

    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(nout["stage_time"], nout["f"], color="C0")
    ax.set_xlabel(r"$t$ after the walls go [$\tau$]")
    ax.set_ylabel(r"$f = N_\mathrm{out} / N$")
    ax.set_title(rf"$\ell = {a.length:g}$, $\mu = {a.mu:g}$, $N = {a.rods}$")
    ax.set_ylim(bottom=0)
    fig.tight_layout()
    png = f"{a.out}/f_t.png"
    fig.savefig(png, dpi=120)
    print(f"wrote {png}")
    return 0 if np.isfinite(nout["f"]).all() else 1


if __name__ == "__main__":
    sys.exit(main())
