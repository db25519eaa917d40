#!/usr/bin/python3
"""The jamming curve of the preparation protocols: phi_J(l) per protocol (mean over seeds, bars
from the lowest to the highest seed), beside the random contact equation phi = <c> v_p / v_ex
(exact excluded volume, <c> = 9.8 and 10.8), published values for short rods and spheres, and the
paper's phi0 (Table 1). Reads results/jamming/*.json (scripts/jamming_curve.py); writes a PNG and
prints the table that docs/validation.md quotes.

usage: scripts/plots/jamming_curve.py [results/jamming] [-o jamming_curve.png]
"""
import argparse
import glob
import json
import math
import os
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def v_p(l):
    return math.pi * l / 4 + math.pi / 6


def v_ex(l):
    return 4 * math.pi / 3 + 2 * math.pi * l + math.pi / 2 * l * l


PAPER = [(10, 0.42), (10, 0.41), (20, 0.24), (20, 0.23), (20, 0.22), (40, 0.10), (40, 0.09), (40, 0.08)]
# Published frictionless or mechanically contracted random packings (backbone l, phi):
# spheres' random close packing 0.64; Williams & Philipse 2003 maximum 0.695 at L/D = 0.4;
# Gonzalez et al. 2023 MRJ maximum 0.721 at L/D = 0.45 (shared/docs/physics-reference.md, section 4).
PUBLISHED = [(0.1, 0.64, "spheres RCP 0.64 (plotted at l = 0.1)"), (0.4, 0.695, "Williams & Philipse 2003"),
             (0.45, 0.721, "González et al. 2023 (MRJ)")]


def load(folder):
    pts = defaultdict(list)
    for p in sorted(glob.glob(os.path.join(folder, "*.json"))):
        with open(p) as f:
            r = json.load(f)
        if "phi_J" not in r:
            continue
        pts[(r["protocol"], r["l"])].append(r)
    return pts


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", nargs="?", default="results/jamming")
    ap.add_argument("-o", "--out", default="jamming_curve.png")
    ap.add_argument("--dpi", type=int, default=130)
    args = ap.parse_args()
    pts = load(args.folder)
    print("| protocol | l | N | seeds | phi_J (mean) | lowest, highest seed | bracket width |")
    print("|---|---|---|---|---|---|---|")
    for (proto, l), rs in sorted(pts.items(), key=lambda kv: (kv[0][0], kv[0][1])):
        phis = [r["phi_J"] for r in rs]
        w = max(r["phi_hi"] - r["phi_lo"] for r in rs)
        print(f"| {proto} | {l:g} | {rs[0]['N']} | {len(rs)} | {sum(phis) / len(phis):.4f} | "
              f"{min(phis):.4f}, {max(phis):.4f} | {w:.4f} |")
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    style = {"compress": ("o", "C0"), "inflate": ("s", "C3")}
    for proto in sorted({k[0] for k in pts}):
        ls = sorted(l for (p, l) in pts if p == proto and l not in (9, 19, 39))
        mean = [sum(r["phi_J"] for r in pts[(proto, l)]) / len(pts[(proto, l)]) for l in ls]
        lo = [m - min(r["phi_J"] for r in pts[(proto, l)]) for m, l in zip(mean, ls)]
        hi = [max(r["phi_J"] for r in pts[(proto, l)]) - m for m, l in zip(mean, ls)]
        mk, c = style.get(proto, ("^", "C2"))
        ax.errorbar(ls, mean, yerr=[lo, hi], marker=mk, color=c, capsize=3, label=f"{proto}: φ_J (backbone ℓ)")
        alt = sorted(l for (p, l) in pts if p == proto and l in (9, 19, 39))
        if alt:
            am = [sum(r["phi_J"] for r in pts[(proto, l)]) / len(pts[(proto, l)]) for l in alt]
            ax.plot([l + 1 for l in alt], am, marker="v", ls="none", color=c, mfc="none",
                    label=f"{proto}: φ_J with backbone ℓ − d (ℓ as total length)")
    xs = [10 * 1.05 ** k for k in range(0, 50)]
    for c, lsty in ((9.8, "--"), (10.8, ":")):
        ax.plot(xs, [c * v_p(x) / v_ex(x) for x in xs], ls=lsty, color="gray", lw=1,
                label=f"random contact equation, ⟨c⟩ = {c}")
    for l, phi, lab in PUBLISHED:
        ax.plot([l], [phi], marker="*", ms=9, ls="none", label=lab)
    ax.plot([p[0] for p in PAPER], [p[1] for p in PAPER], marker="x", ls="none", color="k", ms=7,
            label="paper's φ0 (Table 1)")
    ax.set_xscale("log")
    ax.set_xlabel("backbone length ℓ [d]")
    ax.set_ylabel("jamming packing fraction φ_J")
    ax.set_title("Frictionless jamming of the preparation protocols", fontsize=10)
    ax.legend(fontsize=6.5, loc="lower left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out, dpi=args.dpi)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
