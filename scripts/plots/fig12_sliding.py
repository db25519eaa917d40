#!/usr/bin/python3
"""Fig. 12: fraction of sliding rod-rod contacts versus height z (sliding_z.csv), one curve per
run (the paper: t = 1000, several mu): at the Coulomb cap (solid) and, where the file has it,
slipping over the run's slip window (dashed, same colour; docs/analysis.md). --normalised plots
the at-cap fraction against h/h_max (forces_profile.csv)."""
import os

import figures
from plotlib import find_frame, frame_label, labels_for, parser, plt, read_csv, save, title


def main():
    ap = parser(__doc__, "fig12_sliding.png")
    ap.add_argument("--frame", default=None)
    ap.add_argument("--time", type=float, default=None)
    ap.add_argument("--normalised", action="store_true")
    args = ap.parse_args()
    fig, ax = plt.subplots(figsize=(5, 4))
    curves = []
    for d, lab in zip(args.dirs, labels_for(args, ("l", "mu"))):
        name, xcol = ("forces_profile.csv", "h_over_hmax") if args.normalised else ("sliding_z.csv", "z")
        fd = find_frame(d, args.frame, args.time, need=name)
        c = read_csv(os.path.join(fd, name))
        curves.append((c[xcol], c["sliding_fraction"], c.get("slipping_fraction"), c["contacts"],
                       f"{lab}, {frame_label(fd)}", None))
    figures.sliding_z(ax, curves)
    if args.normalised:
        ax.set_xlabel("height of the contact h / h_max")
    ax.legend(fontsize=7)
    title(ax, "Fig. 12 (paper): sliding contacts versus height")
    save(fig, args.out, args.dpi)


if __name__ == "__main__":
    main()
