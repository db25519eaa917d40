#!/usr/bin/python3
"""Fig. 11: y-z side views of the rods' centres of mass at an intermediate time (red) and a late
time (black), one panel per run (com.csv of two frames). Frames by name (--frames A B) or by
time (--times 1000 20000, the paper's choice); default: the two last frames. Heights are
h = z - z0 above the floor."""
import os

import figures
from plotlib import (find_frame, floor_z, frame_dirs, frame_label, labels_for, parser, plt, read_csv,
                     save, side_view_figure, title)


def main():
    ap = parser(__doc__, "fig11_com.png")
    ap.add_argument("--frames", nargs=2, default=None)
    ap.add_argument("--times", nargs=2, type=float, default=None)
    args = ap.parse_args()
    panels = []
    for d in args.dirs:
        if args.frames:
            fds = [find_frame(d, f) for f in args.frames]
        elif args.times:
            fds = [find_frame(d, None, t, need="com.csv") for t in args.times]
        else:
            fds = frame_dirs(d, "com.csv")[-2:]
        z0 = floor_z(d)
        cs = []
        for fd in fds:
            c = read_csv(os.path.join(fd, "com.csv"))
            c["h"] = [z - z0 for z in c["z"]]
            cs.append((fd, c))
        panels.append(cs)
    ranges = []
    for cs in panels:
        ys = [v for _, c in cs for v in c["y"]]
        hs = [v for _, c in cs for v in c["h"]]
        ranges.append((max(ys) - min(ys) if ys else 1.0, max(hs) - min(hs) if hs else 1.0))
    fig, axes = side_view_figure(args.dirs, ranges)
    for ax, cs, lab in zip(axes[0], panels, labels_for(args)):
        (fa, ca), (fb, cb) = cs[0], cs[-1]
        figures.side_view(ax, (ca["y"], ca["h"], frame_label(fa)), (cb["y"], cb["h"], frame_label(fb)))
        ax.set_title(lab, fontsize=9)
        ax.legend(markerscale=2, fontsize=7, loc="upper right")
    title(fig, "Fig. 11 (paper): centres of mass at an intermediate (red) and a late (black) time")
    save(fig, args.out, args.dpi)


if __name__ == "__main__":
    main()
