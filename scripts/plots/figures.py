"""The drawing of the paper's figures, shared by the figure scripts (fig*.py and sweep_fig*.py,
which `rodpile analyze` and `rodpile sweep --aggregate` run) and the reproduction report
(scripts/reproduction.py). Each function draws prepared data into matplotlib axes; reading the
files, and any overlay such as the paper's own values, stay with the caller. Units are the
analysis files' (docs/analysis.md).
"""
import math

THRESHOLD = 0.3  # the paper's stability criterion on f = N_out / N


def finite(*cols, weight=None):
    """The rows of equal-length columns where every value is a finite number (and, with weight,
    the weight is > 0: a bin that holds something), as lists, one per column."""
    out = [[] for _ in cols]
    for i, row in enumerate(zip(*cols)):
        if weight is not None and not weight[i] > 0:
            continue
        try:
            vals = [float(v) for v in row]
        except (TypeError, ValueError):
            continue
        if all(math.isfinite(v) for v in vals):
            for k, v in enumerate(vals):
                out[k].append(v)
    return out


def f_vs_mu(ax, by_l, threshold=THRESHOLD, colors=None, singles=None):
    """Fig. 4: the final f versus mu, one curve per rod length. by_l: {l: [(mu, f, err)]} (err
    nan or None: no bar); singles: {l: [(mu, f)]}, the single runs as crosses. Log mu when every
    mu > 0."""
    positive = True
    for l in sorted(by_l):
        pts = sorted(by_l[l])
        mu = [p[0] for p in pts]
        err = [0.0 if p[2] is None or not math.isfinite(p[2]) else p[2] for p in pts]
        positive = positive and all(m > 0 for m in mu)
        c = (colors or {}).get(l)
        ax.errorbar(mu, [p[1] for p in pts], yerr=err, marker="o", ms=4, capsize=3, color=c, label=f"ℓ = {l:g}")
        if singles and singles.get(l):
            ax.plot([p[0] for p in singles[l]], [p[1] for p in singles[l]], "x", color=c, alpha=0.5, ms=5)
    ax.axhline(threshold, ls=":", c="k", lw=1)
    if positive and by_l:
        ax.set_xscale("log")
    ax.set_xlabel("friction coefficient μ")
    ax.set_ylabel("f = N_out / N (final)")
    ax.set_ylim(bottom=0)


def f_of_t(ax, curves, threshold=THRESHOLD):
    """Fig. 4: f(t) after the walls go. curves: [(t, f, label or None, color or None)]."""
    for t, f, label, color in curves:
        ax.plot(t, f, lw=1.2, color=color, label=label)
    ax.axhline(threshold, ls=":", c="k", lw=1)
    ax.set_xlabel("time since the walls went t [τ]")
    ax.set_ylabel("f(t) = N_out / N")


def mu_c_line(ax, rows):
    """Fig. 5: the stability line mu_c(l) from the rows of mu_c.csv (dicts of numbers and a
    flag): mu_c with its interval, the grid bracket [mu_left, mu_right] as a grey bar, and the
    lengths without a crossing as open triangles at the edge of the mu range."""
    l_ok, mu_ok, lo, hi = [], [], [], []
    bracket_label = "grid bracket"
    for r in sorted(rows, key=lambda r: r["l"]):
        l, m = r["l"], r["mu_c"]
        if math.isfinite(m):
            ml, mr = r.get("mu_left", math.nan), r.get("mu_right", math.nan)
            if math.isfinite(ml) and math.isfinite(mr):
                ax.plot([l, l], [ml, mr], c="0.75", lw=6, solid_capstyle="butt", zorder=0, label=bracket_label)
                bracket_label = None
            l_ok.append(l)
            mu_ok.append(m)
            lo.append(max(0.0, m - r["mu_c_lo"]) if math.isfinite(r["mu_c_lo"]) else 0.0)
            hi.append(max(0.0, r["mu_c_hi"] - m) if math.isfinite(r["mu_c_hi"]) else 0.0)
        elif r.get("flag") == "always_collapses":
            ax.plot([l], [r["mu_max"]], marker="^", mfc="none", c="C3", ls="none", ms=8)
            ax.annotate(f"collapses at every μ ≤ {r['mu_max']:g}", (l, r["mu_max"]), textcoords="offset points",
                        xytext=(6, 4), fontsize=8)
        elif r.get("flag") == "always_stands":
            ax.plot([l], [r["mu_min"]], marker="v", mfc="none", c="C2", ls="none", ms=8)
            ax.annotate(f"stands at every μ ≥ {r['mu_min']:g}", (l, r["mu_min"]), textcoords="offset points",
                        xytext=(6, -10), fontsize=8)
    if l_ok:
        ax.errorbar(l_ok, mu_ok, yerr=[lo, hi], marker="o", c="C0", capsize=3, ls="--", label="μ_c(ℓ)")
    ax.set_yscale("log")
    ax.set_xlabel("rod length ℓ")
    ax.set_ylabel("friction coefficient μ")
    ax.text(0.97, 0.95, "free-standing", transform=ax.transAxes, ha="right", va="top")
    ax.text(0.03, 0.05, "collapse", transform=ax.transAxes, ha="left", va="bottom")


def orientation(ax, curves):
    """Fig. 6: P(|cos theta|) (theta: rod axis to the vertical), the isotropic density 1 dotted.
    curves: [(abs_cos, density, label, color)]."""
    for c, dens, label, color in curves:
        ax.plot(c, dens, marker="o", ms=3, color=color, label=label)
    ax.axhline(1.0, ls=":", c="gray", lw=1, label="isotropic")
    ax.set_xlabel("|cos θ|  (θ: rod axis to the vertical)")
    ax.set_ylabel("probability density P(cos θ)")
    ax.set_xlim(0, 1)


def contacts_side_end(ax_side, ax_end, curves):
    """Fig. 7: side and end contacts per rod versus the height of the rod centre, h / h_max.
    curves: [(h, side, end, rods per bin or None, label, color)]; empty bins are left out."""
    for h, side, end, rods, label, color in curves:
        x, s, e = finite(h, side, end, weight=rods)
        ax_side.plot(x, s, "o-", ms=3, color=color, label=label)
        ax_end.plot(x, e, "s-", ms=3, color=color, label=label)
    ax_side.set_ylabel("side contacts per rod")
    ax_end.set_ylabel("end contacts per rod")
    for a in (ax_side, ax_end):
        a.set_xlabel("height of the rod centre h / h_max")


def forces(ax, curves):
    """Fig. 9: mean normal force and tangential force over mu versus the contact height.
    curves: [(h, fn, ft_over_mu, contacts per bin or None, label, color)]."""
    for h, fn, ftm, n, label, color in curves:
        x, a, b = finite(h, fn, ftm, weight=n)
        ax.plot(x, a, "o-", ms=3, color=color, label=f"⟨f_n⟩ {label}")
        ax.plot(x, b, "s--", ms=3, color=color, label=f"⟨f_t⟩/μ {label}")
    ax.set_xlabel("height of the contact h / h_max")
    ax.set_ylabel("contact force [k_n d]")


def pressure(ax, curves):
    """Fig. 9: the vertical stress sigma_zz of each slab and the hydrostatic rho_m g (h_max - h).
    curves: [(h, sigma_zz, hydrostatic, label, color)]."""
    for h, szz, hyd, label, color in curves:
        x, a = finite(h, szz)
        ax.plot(x, a, "o-", ms=3, color=color, label=f"σ_zz {label}")
        x, b = finite(h, hyd)
        ax.plot(x, b, ":", color=color, label=f"ρ_m g (h_max − h) {label}")
    ax.set_xlabel("height of the slab h / h_max")
    ax.set_ylabel("vertical stress σ_zz [k_n / d]")


def side_view(ax, early, late, walls=None):
    """Fig. 11: the centres of mass seen along x at two moments. early, late: (y, h, label) with h
    the height above the floor; walls: (y_lo, y_hi) of the box before the walls went, dashed."""
    n = max(1, len(early[0]))
    s = max(1.0, min(10.0, 6000.0 / n))
    ax.scatter(late[0], late[1], s=s, c="black", lw=0, label=late[2])
    ax.scatter(early[0], early[1], s=s, c="red", lw=0, alpha=0.6, label=early[2])
    if walls:
        for y in walls:
            ax.axvline(y, c="0.6", lw=0.8, ls="--")
    ax.set_aspect("equal")
    ax.set_xlabel("y [d]")
    ax.set_ylabel("h = z − z₀ [d]")


def sliding_z(ax, curves, height_vertical=False):
    """Fig. 12: the fraction of contacts at the Coulomb cap (solid) and, where given, of slipping
    contacts (dashed) versus the contact height z - z0. curves: [(z, at_cap, slipping or None,
    contacts per bin, label, color)]. The paper's Fig. 12 is "f_sl vs. height z": the height on
    the horizontal axis, unless height_vertical."""
    for z, cap, slip, n, label, color in curves:
        zz, a = finite(z, cap, weight=n)
        xy = (a, zz) if height_vertical else (zz, a)
        (line,) = ax.plot(*xy, "o-", ms=3, color=color, label=f"{label}: at the cap" if slip is not None else label)
        if slip is not None:
            zz, b = finite(z, slip, weight=n)
            xy = (b, zz) if height_vertical else (zz, b)
            ax.plot(*xy, "s--", ms=2, color=line.get_color(), label=f"{label}: slipping")
    frac, height = "fraction of sliding contacts", "height of the contact z − z₀ [d]"
    ax.set_xlabel(frac if height_vertical else height)
    ax.set_ylabel(height if height_vertical else frac)
    (ax.set_xlim if height_vertical else ax.set_ylim)(-0.02, 1.02)
