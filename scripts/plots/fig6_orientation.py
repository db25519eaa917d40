#!/usr/bin/python3
"""Fig. 6: P(cos theta) of the rod axes after settling (orientation.csv), one curve per run;
the legend gives the order parameter 1 - 3<cos^2 theta> from summary.json."""
import os

import figures
from plotlib import find_frame, labels_for, parser, plt, read_csv, read_json, save, title


def main():
    ap = parser(__doc__, "fig6_orientation.png")
    ap.add_argument("--frame", default=None, help="frame sub-directory (default: settled if present, else last)")
    args = ap.parse_args()
    fig, ax = plt.subplots(figsize=(5, 4))
    curves = []
    for d, lab in zip(args.dirs, labels_for(args)):
        fd = pick(d, args.frame)
        c = read_csv(os.path.join(fd, "orientation.csv"))
        op = read_json(os.path.join(fd, "summary.json")).get("scalars", {}).get("order_parameter")
        curves.append((c["cos"], c["density"], f"{lab}  (1-3⟨cos²θ⟩={op:.3f})" if op is not None else lab, None))
    figures.orientation(ax, curves)
    ax.legend(fontsize=7)
    title(ax, "Fig. 6 (paper): rod orientations after settling")
    save(fig, args.out, args.dpi)


def pick(d, frame):
    if frame is None:
        try:
            return find_frame(d, "settled", need="orientation.csv")
        except SystemExit:
            return find_frame(d, need="orientation.csv")
    return find_frame(d, frame, need="orientation.csv")


if __name__ == "__main__":
    main()
