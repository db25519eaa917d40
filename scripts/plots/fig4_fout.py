#!/usr/bin/python3
"""Fig. 4: fraction f = N_out/N of rods that left the original box.

Left panel: f(t) of every run: the run's own collapse_nout.csv (f every collapse.nout_interval,
so the first fast rise is resolved) where the directory holds it, else the analysed frames'
fout.csv or series.csv. Right panel: final f versus mu, runs
grouped by rod length l (mean and spread over runs with the same l and mu, e.g. several phi0 or
seeds), with the stability threshold f = 0.3 dotted.
"""
import math
import os
from collections import defaultdict

import figures
from plotlib import analysis_root, labels_for, meta, parser, plt, read_csv, save, title


def f_series(d):
    """(t, f) after the walls went: collapse_nout.csv of a run dir, else the analysis tables."""
    p = os.path.join(d, "collapse_nout.csv")
    if os.path.isfile(p):
        c = read_csv(p)
        if c.get("stage_time"):
            return c["stage_time"], c["f"]
    root = analysis_root(d)
    for name, tcol, fcol in (("fout.csv", "time", "f"), ("series.csv", "time", "f_out")):
        p = os.path.join(root, name)
        if os.path.isfile(p):
            c = read_csv(p)
            return c[tcol], c[fcol]
    raise SystemExit(f"{d}: no fout.csv or series.csv")


def main():
    ap = parser(__doc__, "fig4_fout.png")
    ap.add_argument("--threshold", type=float, default=0.3)
    ap.add_argument("--title", default="Fig. 4 (paper): fraction f = N_out/N of rods outside the original box")
    args = ap.parse_args()
    labs = labels_for(args)
    fig, (ax_t, ax_mu) = plt.subplots(1, 2, figsize=(10, 4))
    groups = defaultdict(lambda: defaultdict(list))
    curves = []
    for d, lab in zip(args.dirs, labs):
        t, f = f_series(d)
        curves.append((t, f, lab, None))
        m = meta(d)
        if f and m.get("mu") is not None:
            groups[m.get("l", math.nan)][m["mu"]].append(f[-1])
    figures.f_of_t(ax_t, curves, args.threshold)
    if len(args.dirs) <= 12:
        ax_t.legend(fontsize=7)
    # mean and half the spread over the runs with the same l and mu
    by_l = {l: [(mu, sum(v) / len(v), (max(v) - min(v)) / 2 if len(v) > 1 else 0.0) for mu, v in sorted(g.items())]
            for l, g in groups.items()}
    figures.f_vs_mu(ax_mu, by_l, args.threshold)
    ax_mu.set_ylim(-0.02, 1.02)
    ax_t.set_title("f(t) after the walls were removed", fontsize=9)
    ax_mu.set_title("final f versus friction μ", fontsize=9)
    if groups:
        ax_mu.legend()
    title(fig, args.title)
    save(fig, args.out, args.dpi)


if __name__ == "__main__":
    main()
