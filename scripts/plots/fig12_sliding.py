#!/usr/bin/python3
"""Fig. 12: fraction of sliding rod-rod contacts versus height z (sliding_z.csv), one curve per
run (the paper: t = 1000, several mu): at the Coulomb cap (solid) and, where the file has it,
slipping over the run's slip window (dashed, same colour; docs/analysis.md). --normalised plots
the at-cap fraction against h/h_max (forces_profile.csv)."""
import math
import os

from plotlib import find_frame, frame_label, labels_for, parser, plt, read_csv, save, title


def main():
    ap = parser(__doc__, "fig12_sliding.png")
    ap.add_argument("--frame", default=None)
    ap.add_argument("--time", type=float, default=None)
    ap.add_argument("--normalised", action="store_true")
    args = ap.parse_args()
    fig, ax = plt.subplots(figsize=(5, 4))
    for d, lab in zip(args.dirs, labels_for(args, ("l", "mu"))):
        name, xcol = ("forces_profile.csv", "h_over_hmax") if args.normalised else ("sliding_z.csv", "z")
        fd = find_frame(d, args.frame, args.time, need=name)
        c = read_csv(os.path.join(fd, name))
        lab = f"{lab}, {frame_label(fd)}"
        pts = [(x, f) for x, f, n in zip(c[xcol], c["sliding_fraction"], c["contacts"]) if n > 0 and not math.isnan(f)]
        (line,) = ax.plot([p[0] for p in pts], [p[1] for p in pts], "-o", ms=3, label=f"{lab}: at the cap")
        if "slipping_fraction" in c:
            sl = [(x, f) for x, f, n in zip(c[xcol], c["slipping_fraction"], c["contacts"]) if n > 0 and not math.isnan(f)]
            ax.plot([p[0] for p in sl], [p[1] for p in sl], "--s", ms=2, color=line.get_color(), label=f"{lab}: slipping")
    ax.set_ylabel("fraction of sliding contacts f_sl")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("height of the contact h / h_max" if args.normalised else "height of the contact z − z₀ [d]")
    ax.legend(fontsize=7)
    title(ax, "Fig. 12 (paper): sliding contacts versus height")
    save(fig, args.out, args.dpi)


if __name__ == "__main__":
    main()
