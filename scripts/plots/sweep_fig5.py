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

from plotlib import num, plt, read_csv_rows, save, sweep_args


def main():
    agg_dir, out = sweep_args(__doc__, "sweep_fig5.png")
    data = sorted(read_csv_rows(os.path.join(agg_dir, "mu_c.csv")), key=lambda r: num(r["l"]))
    fig, ax = plt.subplots(figsize=(5.5, 4))
    l_ok, mu_ok, lo, hi = [], [], [], []
    bracket_label = "grid bracket"
    for r in data:
        l, m = num(r["l"]), num(r["mu_c"])
        if not math.isnan(m):
            ml, mr = num(r.get("mu_left", "nan")), num(r.get("mu_right", "nan"))
            if not (math.isnan(ml) or math.isnan(mr)):
                ax.plot([l, l], [ml, mr], c="0.75", lw=6, solid_capstyle="butt", zorder=0, label=bracket_label)
                bracket_label = None
            l_ok.append(l)
            mu_ok.append(m)
            lo.append(max(0.0, m - num(r["mu_c_lo"])))
            hi.append(max(0.0, num(r["mu_c_hi"]) - m))
        elif r["flag"] == "always_collapses":
            ax.plot([l], [num(r["mu_max"])], marker="^", mfc="none", c="C3", ls="none")
            ax.annotate("collapses at all μ", (l, num(r["mu_max"])), textcoords="offset points", xytext=(6, 4),
                        fontsize=8)
        elif r["flag"] == "always_stands":
            ax.plot([l], [num(r["mu_min"])], marker="v", mfc="none", c="C2", ls="none")
            ax.annotate("stands at all μ", (l, num(r["mu_min"])), textcoords="offset points", xytext=(6, -10),
                        fontsize=8)
    if l_ok:
        ax.errorbar(l_ok, mu_ok, yerr=[lo, hi], marker="o", c="C0", capsize=3, ls="--", label="μ_c(l)")
    ax.set_yscale("log")
    ax.set_xlabel("rod length l")
    ax.set_ylabel("friction coefficient μ")
    ax.set_title("Stability phase diagram (paper Fig. 5)")
    ax.text(0.97, 0.95, "free-standing", transform=ax.transAxes, ha="right", va="top")
    ax.text(0.03, 0.05, "collapse", transform=ax.transAxes, ha="left", va="bottom")
    if l_ok:
        ax.legend(frameon=False, loc="center right")
    save(fig, out, 150)


if __name__ == "__main__":
    main()
