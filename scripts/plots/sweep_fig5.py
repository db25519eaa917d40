#!/usr/bin/python3
"""Fig. 5 of the paper from a sweep: the stability line mu_c(l) in the (l, mu) plane.

Reads AGG_DIR/mu_c.csv (written by `rodpile sweep --aggregate DIR`): mu_c with its interval
[mu_c_lo, mu_c_hi] (error bar) and the grid bracket [mu_left, mu_right] around the crossing (grey
bar: the interpolation error of a coarse mu grid); lengths without a crossing are drawn as open triangles at the edge of the
studied mu range (up: always collapses, mu_c > mu_max; down: always stands, mu_c < mu_min).
Only reading and drawing happens here. Run with Debian's /usr/bin/python3.

usage: sweep_fig5.py AGG_DIR [--out fig5.png]
"""
import math
import os

import figures
from plotlib import num, plt, read_csv_rows, save, sweep_args


def main():
    agg_dir, out = sweep_args(__doc__, "sweep_fig5.png")
    data = sorted(read_csv_rows(os.path.join(agg_dir, "mu_c.csv")), key=lambda r: num(r["l"]))
    fig, ax = plt.subplots(figsize=(5.5, 4))
    keys = ("l", "mu_c", "mu_c_lo", "mu_c_hi", "mu_left", "mu_right", "mu_min", "mu_max")
    rows = [dict({k: num(r.get(k, "nan")) for k in keys}, flag=r.get("flag", "")) for r in data]
    figures.mu_c_line(ax, rows)
    ax.set_title("Stability phase diagram (paper Fig. 5)")
    if any(math.isfinite(r["mu_c"]) for r in rows):
        ax.legend(frameon=False, loc="center right")
    save(fig, out, 150)


if __name__ == "__main__":
    main()
