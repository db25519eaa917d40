#!/usr/bin/python3
"""Fig. 7: side contacts (left) and end contacts (right) per rod versus h/h_max before the walls
are removed (contacts_profile.csv), one curve per run."""
import os

from fig6_orientation import pick
import figures
from plotlib import labels_for, parser, plt, read_csv, save, title


def main():
    ap = parser(__doc__, "fig7_contacts.png")
    ap.add_argument("--frame", default=None, help="frame sub-directory (default: settled if present, else last)")
    args = ap.parse_args()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 4))
    curves = []
    for d, lab in zip(args.dirs, labels_for(args)):
        c = read_csv(os.path.join(pick(d, args.frame), "contacts_profile.csv"))
        curves.append((c["h_over_hmax"], c["side_per_rod"], c["end_per_rod"], c.get("rods"), lab, None))
    figures.contacts_side_end(a1, a2, curves)
    for a in (a1, a2):
        a.legend(fontsize=7)
    title(fig, "Fig. 7 (paper): side and end contacts per rod versus height, before wall removal")
    save(fig, args.out, args.dpi)


if __name__ == "__main__":
    main()
