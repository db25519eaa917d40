#!/usr/bin/python3
"""Fig. 9: mean |f_n| and |f_t|/mu of rod-rod contacts versus h/h_max (forces_profile.csv), and
the vertical contact stress sigma_zz against rho_m g (h_max - h) (pressure_profile.csv)."""
import os

from fig6_orientation import pick
import figures
from plotlib import labels_for, parser, plt, read_csv, save, title


def main():
    ap = parser(__doc__, "fig9_forces.png")
    ap.add_argument("--frame", default=None, help="frame sub-directory (default: settled if present, else last)")
    args = ap.parse_args()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    fc, pc = [], []
    for k, (d, lab) in enumerate(zip(args.dirs, labels_for(args))):
        fd = pick(d, args.frame)
        col = f"C{k % 10}"
        f = read_csv(os.path.join(fd, "forces_profile.csv"))
        fc.append((f["h_over_hmax"], f["fn_mean"], f["ft_over_mu"], f.get("contacts"), lab, col))
        p = read_csv(os.path.join(fd, "pressure_profile.csv"))
        pc.append((p["h_over_hmax"], p["sigma_zz"], p["hydrostatic"], lab, col))
    figures.forces(a1, fc)
    figures.pressure(a2, pc)
    a1.set_title("mean contact forces", fontsize=9)
    a2.set_title("vertical stress and hydrostatic pressure", fontsize=9)
    a1.legend(fontsize=6)
    a2.legend(fontsize=6)
    title(fig, "Fig. 9 (paper): forces and pressure versus height, before wall removal")
    save(fig, args.out, args.dpi)


if __name__ == "__main__":
    main()
