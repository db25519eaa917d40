#!/usr/bin/python3
"""The tube-lift sweep's result (examples/sweeps/tube_lift.toml, docs/walls.md): the probability
that a pile collapses when its tube is lifted, against its height H/L, beside Trepanier &
Franklin's finding for L/d < 24 (PRE 82, 011308 (2010)): piles shorter than about L/4 never
collapsed, taller than about 3L/4 always did, and in between the probability grew about linearly.

  scripts/tube_lift.py SWEEP_DIR [--out DIR]
  scripts/tube_lift.py results/tube_lift/runs.csv [--out DIR]     (again from the committed rows)

Reads SWEEP_DIR/runs/*/summary.json (finished runs only), groups them by N, and writes into DIR
(default: SWEEP_DIR) runs.csv (one row per run, what the rest is made from), tube_lift.csv (one
row per height: N, H/L mean and spread, seeds, collapses
by the run's criterion f > tube.collapse_f with the binomial standard error, mean f, mean final
height over initial height) and tube_lift.png. H is the pile's height when the lift starts (the
top of the highest rod above the floor), L = l + d the rod's full length.
"""
import csv
import glob
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from run_layer import stages  # noqa: E402  (summary.json by the code base's one rule)


FIELDS = ["n", "seed", "L", "h", "f", "collapsed", "height_ratio", "D", "collapse_f"]


def load(sweep):
    if sweep.endswith(".csv"):
        with open(sweep) as fh:
            return [{k: (int(v) if k in ("n", "seed") else v == "True" if k == "collapsed" else float(v))
                     for k, v in r.items()} for r in csv.DictReader(fh)]
    rows = []
    for sj in sorted(glob.glob(os.path.join(sweep, "runs", "*", "summary.json"))):
        with open(sj) as fh:
            s = json.load(fh)
        if s.get("status") != "done":
            continue
        st = stages(s)
        lift = st.get("lift")
        if not lift:
            continue
        cfg = s["config"]
        L = cfg["system"]["length"] + cfg["system"]["diameter"]
        rows.append(dict(n=s.get("N", cfg["system"]["rods"]), seed=cfg["run"]["seed"], L=L,
                         h=lift["pile_height"] / L, f=lift["f"], collapsed=bool(lift["collapsed"]),
                         height_ratio=lift.get("final_height", float("nan")) / lift["pile_height"],
                         D=cfg["tube"]["diameter"], collapse_f=cfg["tube"]["collapse_f"]))
    return rows


def mean_sd(xs):
    m = sum(xs) / len(xs)
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else float("nan")
    return m, sd


def table(rows):
    out = []
    for n in sorted({r["n"] for r in rows}):
        g = [r for r in rows if r["n"] == n]
        h, hsd = mean_sd([r["h"] for r in g])
        k = sum(r["collapsed"] for r in g)
        p = k / len(g)
        p3 = sum(r["f"] > 0.3 for r in g) / len(g)  # the paper's threshold for its columns
        out.append(dict(N=n, H_over_L=h, H_over_L_sd=hsd, seeds=len(g), collapsed=k, p_collapse=p,
                        p_se=math.sqrt(p * (1 - p) / len(g)), p_f03=p3, p_f03_se=math.sqrt(p3 * (1 - p3) / len(g)),
                        f_mean=mean_sd([r["f"] for r in g])[0],
                        height_ratio_mean=mean_sd([r["height_ratio"] for r in g])[0]))
    return out


def trepanier_franklin(h):
    """Their finding as a curve: 0 below H/L = 1/4, 1 above 3/4, linear in between."""
    return min(1.0, max(0.0, (h - 0.25) / 0.5))


def main():
    args = sys.argv[1:]
    if not args or args[0].startswith("-"):
        print(__doc__)
        return 2
    sweep = args[0]
    out = args[args.index("--out") + 1] if "--out" in args else (
        os.path.dirname(sweep) or "." if sweep.endswith(".csv") else sweep)
    rows = load(sweep)
    if not rows:
        raise SystemExit(f"{sweep}: no finished tube-lift runs (runs/*/summary.json with a lift stage)")
    t = table(rows)
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "runs.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FIELDS)
        w.writeheader()
        for r in sorted(rows, key=lambda r: (r["n"], r["seed"])):
            w.writerow({k: r[k] for k in FIELDS})
    with open(os.path.join(out, "tube_lift.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(t[0].keys()))
        w.writeheader()
        for r in t:
            w.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})
    print(f"D = {rows[0]['D']:g}, L = {rows[0]['L']:g} (D/L = {rows[0]['D'] / rows[0]['L']:.2f}); "
          f"collapsed: f > {rows[0]['collapse_f']:g}")
    print(f"{'N':>5} {'H/L':>12} {'seeds':>5} {'P(collapse)':>14} {'P(f > 0.3)':>14} {'T&F':>5} {'<f>':>6} "
          f"{'H_end/H':>7}")
    for r in t:
        print(f"{r['N']:>5} {r['H_over_L']:>6.2f} ± {r['H_over_L_sd']:<4.2f} {r['seeds']:>5} "
              f"{r['p_collapse']:>6.2f} ± {r['p_se']:<5.2f} {r['p_f03']:>6.2f} ± {r['p_f03_se']:<5.2f} "
              f"{trepanier_franklin(r['H_over_L']):>5.2f} {r['f_mean']:>6.3f} {r['height_ratio_mean']:>7.2f}")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    ax.errorbar([r["H_over_L"] for r in t], [r["p_collapse"] for r in t], yerr=[r["p_se"] for r in t],
                xerr=[0.0 if math.isnan(r["H_over_L_sd"]) else r["H_over_L_sd"] for r in t], fmt="o", capsize=3,
                label=f"rodpile, f > {rows[0]['collapse_f']:g} (binomial s.e.)")
    ax.errorbar([r["H_over_L"] for r in t], [r["p_f03"] for r in t], yerr=[r["p_f03_se"] for r in t], fmt="s",
                mfc="none", capsize=3, label="rodpile, f > 0.3")
    hs = [0.01 * k for k in range(0, 301)]
    ax.plot(hs, [trepanier_franklin(h) for h in hs], "k--", lw=1, label="Trepanier & Franklin (L/d < 24)")
    ax.set_xlabel("pile height H / L")
    ax.set_ylabel("P(collapse)")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title(f"tube lift, L/d = {rows[0]['L']:g}, D/L = {rows[0]['D'] / rows[0]['L']:.2f}", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "tube_lift.png"), dpi=120)
    print(f"wrote {os.path.join(out, 'tube_lift.csv')} and tube_lift.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
