#!/usr/bin/python3
"""Fig. 4 of the paper from a sweep: f = N_out/N versus mu, one curve per rod length l.

Reads AGG_DIR/f_vs_mu.csv (mean and standard error over seeds and phi0, written by
`rodpile sweep --aggregate DIR`) and the threshold from AGG_DIR/mu_c.csv. Only reading and
drawing happens here. Run with Debian's /usr/bin/python3 (it has matplotlib).

usage: sweep_fig4.py AGG_DIR [--out fig4.png]
"""
import math
import os

import figures
from plotlib import num, plt, read_csv_rows, save, sweep_args


def main():
    agg_dir, out = sweep_args(__doc__, "sweep_fig4.png")
    data = read_csv_rows(os.path.join(agg_dir, "f_vs_mu.csv"))
    thr = 0.3
    mp = os.path.join(agg_dir, "mu_c.csv")
    if os.path.isfile(mp):
        for r in read_csv_rows(mp):
            if not math.isnan(num(r.get("threshold"))):
                thr = num(r["threshold"])
    by_l = {}
    for r in data:
        by_l.setdefault(num(r["l"]), []).append((num(r["mu"]), num(r["f_mean"]), num(r["f_sem"])))
    fig, ax = plt.subplots(figsize=(5.5, 4))
    figures.f_vs_mu(ax, by_l, thr)
    ax.set_title("Fraction of rods leaving the box (paper Fig. 4)")
    ax.legend(frameon=False)
    save(fig, out, 150)


if __name__ == "__main__":
    main()
