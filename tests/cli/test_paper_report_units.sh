#!/usr/bin/env bash
# scripts/paper_report.py's pure functions (the report's readings of a point's tables) on inputs
# laid out by hand with known answers; tests/cli/test_paper_report.sh runs the report end to end.
# Usage: bash tests/cli/test_paper_report_units.sh BUILD/rodpile SOURCE_DIR (the build is unused)
set -euo pipefail
src="$2"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
py=/usr/bin/python3
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
if "$py" -c 'import matplotlib, numpy' >/dev/null 2>&1; then
  # load_free_fit: slabs built on an exact line phi_k = 0.2 + 0.5 delta_k (slab phi_k =
  # phi n_k/(N (hi - lo)) from the centre counts) give back intercept 0.2 and slope 0.5 to 1e-12;
  # slabs outside the band, with an absurd overlap, are left out; under 3 slabs or no spread in
  # the overlap there is no line.
  "$py" - "$src/scripts" <<'PY' || fail "load_free_fit does not recover an exact line"
import sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import paper_report as pr
lo = np.arange(20) * 0.05
hi = lo + 0.05
rods = np.array([37, 52, 61, 55, 58, 49, 60, 47, 51, 44, 48, 42, 40, 39, 41, 35, 33, 30, 31, 20], float)
n, phi = rods.sum(), 0.25
phik = phi * rods / n / (hi - lo)
delta = np.where((lo >= 0.1 - 1e-12) & (hi <= 0.9 + 1e-12), (phik - 0.2) / 0.5, 99.0)
c, s, k = pr.load_free_fit(lo, hi, rods, delta, phi, n, (0.1, 0.9))
assert abs(c - 0.2) < 1e-12 and abs(s - 0.5) < 1e-12 and k == 16, (c, s, k)
assert pr.load_free_fit(lo[2:4], hi[2:4], rods[2:4], delta[2:4], phi, n, (0.1, 0.9)) is None
assert pr.load_free_fit(lo, hi, rods, np.full(20, 0.03), phi, n, (0.1, 0.9)) is None
assert abs(pr.compaction(0.1, 0.1256) - 0.256) < 1e-12 and pr.pct(-0.0012) == "−0.1%"
PY
  # strain_zones (Fig. 10): rods laid out by hand in each zone with known strains. The settled
  # column reaches h = 90 above the floor z0 = -5 (upper third h_ref >= 60, lower third < 30),
  # the box is y in [0, 40], the base h < 9: the median of each zone is its own rods' (invalid
  # rods and rods in no zone left out), and an empty zone has no median.
  "$py" - "$src/scripts" <<'PY' || fail "strain_zones does not give each zone's median"
import math, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import paper_report as pr
z0, ly = -5.0, 40.0
rows = [  # (y, h now, h_ref, shear, valid)
    (20, 80, 90, 0.1, 1), (20, 70, 70, 0.2, 1), (20, 60, 60, 0.3, 1), (20, 70, 80, 9.0, 0),  # upper
    (20, 20, 29, 1.0, 1), (20, 15, 10, 2.0, 1),                                            # lower
    (15, 5, 40, 0.4, 1), (25, 8, 45, 0.6, 1),                                              # base, centre
    (-3, 2, 50, 3.0, 1), (45, 1, 50, 5.0, 1), (50, 3, 45, 4.0, 1),                         # base, outside
    (5, 5, 40, 7.0, 1), (20, 40, 45, 8.0, 1)]                                              # in no zone
a = np.array(rows, float)
c = {"y": a[:, 0], "z": a[:, 1] + z0, "z_ref": a[:, 2] + z0, "shear": a[:, 3], "valid": a[:, 4]}
z = pr.strain_zones(c, z0, ly)
want = {"upper third": (0.2, 3), "lower third": (1.5, 2), "base, centre": (0.5, 2),
        "base, outside the box": (4.0, 3)}
for k, (m, n) in want.items():
    assert abs(z[k][0] - m) < 1e-12 and z[k][1] == n, (k, z[k], m, n)
c["valid"][:] = 0
assert all(math.isnan(m) and n == 0 for m, n in pr.strain_zones(c, z0, ly).values())
PY
  # com_motion (Fig. 11): rods laid out by hand between two frames (ids in another order in the
  # second). The column in the box (y in [0, 40]) reaches h = 90 above the floor z0 = -5 at
  # t = 1000 (thirds at h = 30 and 60); a rod outside the box is left out; a rod that crosses
  # x's period (lx = 50) moved 0.5 d, not 49.5 d; "still" is a move below STILL_D = 1 d.
  "$py" - "$src/scripts" <<'PY' || fail "com_motion does not count the still rods per third"
import math, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import paper_report as pr
assert pr.STILL_D == 1.0
z0, lx, ly = -5.0, 50.0, 40.0
rows = [  # (id, x, y, h at t = 1000, x, y, h at t = 20000)
    (0, 10, 20, 5, 10, 20, 5.2),       # lower, still
    (1, 49.8, 20, 10, 0.3, 20, 10),    # lower, still across the period (0.5 d)
    (2, 10, 20, 20, 10, 22, 20),       # lower, moved 2 d
    (3, 10, 20, 40, 10, 20.9, 40),     # middle, still (0.9 d)
    (4, 10, 20, 70, 10, 60, 3),        # upper, moved
    (5, 10, 20, 90, 10, 70, 2),        # upper (the top), moved
    (6, 10, 20, 80, 10, 20, 80),       # upper, still
    (7, 10, 45, 1, 10, 80, 1)]         # outside the box at t = 1000: left out
r = np.array(rows, float)
a = {"id": r[:, 0], "x": r[:, 1], "y": r[:, 2], "z": r[:, 3] + z0}
perm = [3, 7, 0, 5, 1, 6, 2, 4]
b = {"id": r[perm, 0], "x": r[perm, 4], "y": r[perm, 5], "z": r[perm, 6] + z0}
m = pr.com_motion(a, b, z0, lx, ly)
assert m["lower third"] == (3, 2 / 3) and m["middle third"] == (1, 1.0), m
assert m["upper third"] == (3, 1 / 3) and m["moved"] == (3, 2 / 3), m
b["id"] = b["id"] + 1
try:
    pr.com_motion(a, b, z0, lx, ly)
    raise SystemExit("frames with different rods were compared")
except ValueError:
    pass
PY
  # fig11_reading: the paper states the solid lower part and "from the top" for panels A and B
  # (mu = 0.08, 0.07), so mu = 0.06's numbers do not count there; "erodes further at 0.06" needs
  # all three panels and more movers at 0.06 than at each higher mu; "its core remains" is 0.06's
  # core height ratio at least 0.5.
  "$py" - "$src/scripts" <<'PY' || fail "fig11_reading misreads the Fig. 11 runs"
import sys
sys.path.insert(0, sys.argv[1])
import paper_report as pr
assert pr.CORE_FRAC == 0.5
def m(lower, moved, top):
    return {"lower third": (100, lower), "moved": (moved, top)}
own = [(0.08, m(0.999, 251, 0.92), 0.9), (0.07, m(0.95, 1024, 0.98), 0.85), (0.06, m(0.30, 3000, 0.30), 0.56)]
t = pr.fig11_reading(own)
assert "of the lower third still): agrees (lowest 0.950, at μ = 0.07)" in t, t
assert "started in the upper third): agrees (lowest 0.920, at μ = 0.08)" in t, t
assert "moved: 251 at μ = 0.08, 1024 at μ = 0.07, 3000 at μ = 0.06): agrees." in t, t
assert t.endswith("of the settled one): agrees (0.560)."), t
t = pr.fig11_reading([own[0], (0.07, m(0.85, 1024, 0.40), 0.85), (0.06, m(0.30, 900, 0.40), 0.34)])
assert "still): disagrees (lowest 0.850" in t and "third): disagrees (lowest 0.400, at μ = 0.07)" in t, t
assert "900 at μ = 0.06): disagrees." in t and t.endswith("settled one): disagrees (0.340)."), t
t = pr.fig11_reading(own[:2])
assert t.endswith("settled one): no reading (–).") and "1024 at μ = 0.07): no reading." in t, t
assert "still): agrees" in t, t
assert pr.fig11_reading([]).count("no reading") == 4
PY
  # core_height: the 95th percentile of h = z - z0 over the rods in the middle half of the box
  # (y in [ly/4, 3 ly/4]): 101 rods at h = 0..100 in the middle give 95, the rods outside none.
  "$py" - "$src/scripts" <<'PY' || fail "core_height does not take the middle half of the box"
import math, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import paper_report as pr
z0, ly = -5.0, 40.0
h = np.arange(101.0)
c = {"y": np.concatenate([np.full(101, 20.0), [5.0, 35.0, -10.0]]),
     "z": np.concatenate([h, [500.0, 600.0, 700.0]]) + z0}
assert abs(pr.core_height(c, z0, ly) - 95.0) < 1e-9, pr.core_height(c, z0, ly)
assert math.isnan(pr.core_height({"y": np.array([1.0]), "z": np.array([3.0])}, z0, ly))
PY
  # sliding_parts (Fig. 12): bins at z = 10, 50, 90, 100 with 10, 30, 20, 40 contacts and
  # fractions 0.1, 0.2, 0.5, 0.9; the highest bin with contacts is 100, so the upper part is
  # z >= 80: upper (20*0.5 + 40*0.9)/60 = 46/60, below (10*0.1 + 30*0.2)/40 = 7/40, all 53/100;
  # a bin with no contacts higher up (z = 120, fraction nan) moves nothing.
  "$py" - "$src/scripts" <<'PY' || fail "sliding_parts does not weight by contacts"
import math, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import paper_report as pr
assert pr.TOP_PART == 0.8
c = {"z": np.array([10.0, 50, 90, 100, 120]), "contacts": np.array([10.0, 30, 20, 40, 0]),
     "sliding_fraction": np.array([0.1, 0.2, 0.5, 0.9, math.nan])}
p = pr.sliding_parts(c, "sliding_fraction")
assert abs(p["upper"] - 46 / 60) < 1e-12 and abs(p["below"] - 7 / 40) < 1e-12 and abs(p["all"] - 0.53) < 1e-12, p
# fig12_reading: stable columns (f < 0.3) read below their upper part against 0.2; the whole
# column's fraction rising strictly as mu falls; upper part above the part below in every column.
def parts(a, u, b):
    return {"all": a, "upper": u, "below": b}
rows = [(0.1, 0.09, parts(0.13, 0.44, 0.085), parts(0.05, 0.2, 0.03)),
        (0.04, 0.73, parts(0.89, 0.99, 0.88), parts(0.9, 0.98, 0.9)),
        (0.07, 0.22, parts(0.35, 0.87, 0.15), parts(0.29, 0.89, 0.1))]
t = pr.fig12_reading(rows)
assert "apart): agrees (0.085 at μ = 0.1, 0.150 at μ = 0.07)." in t and "It fails" not in t, t
assert "decreasing μ: agrees (0.130 at μ = 0.1, 0.350 at μ = 0.07, 0.890 at μ = 0.04)" in t, t
assert "below it): agrees (0.440 against 0.085 at μ = 0.1" in t, t
rows[2] = (0.07, 0.22, parts(0.35, 0.10, 0.283), parts(0.29, 0.89, 0.21))
rows.append((0.06, 0.5, parts(0.30, 0.9, 0.6), parts(0.3, 0.9, 0.6)))
t = pr.fig12_reading(rows)
assert "apart): disagrees (0.085 at μ = 0.1, 0.283 at μ = 0.07). It fails at μ = 0.07 (f = 0.220 at the end, " \
       "slipping fraction 0.210 below its upper part)" in t, t
assert "decreasing μ: disagrees" in t and "below it): disagrees" in t, t
PY
  # settled_reading (Figs. 6, 7, 9): Fig. 2A's column (l = 40, phi0 = 0.1) against order
  # parameter 0.2 within 0.05, the others below it, side contacts within 0.25 of 7-7.5, end
  # contacts within 20% of 1 (l = 20) and 0.5 (l = 40), the pressure ratio within 0.1 of 1; the
  # cause named when l = 40's order parameter rises with its compaction.
  "$py" - "$src/scripts" <<'PY' || fail "settled_reading misreads the settled columns"
import sys
sys.path.insert(0, sys.argv[1])
import paper_report as pr
assert (pr.OP_TOL, pr.SIDE_TOL, pr.END_TOL, pr.P_TOL) == (0.05, 0.25, 0.2, 0.1)
def r(l, phi0, op, side, end, hydro, comp):
    return dict(l=l, phi0=phi0, op=op, side=side, end=end, hydro=hydro, weight=1.0, compaction=comp)
rows = [r(10, 0.42, 0.05, 7.3, 2.0, 0.98, 0.04), r(20, 0.24, 0.1, 7.6, 1.15, 0.96, 0.1),
        r(40, 0.1, 0.24, 7.7, 0.59, 0.93, 0.3), r(40, 0.09, 0.2, 7.5, 0.55, 0.94, 0.35)]
t = pr.settled_reading(rows)
assert "(within 0.05): agrees (0.240)." in t and "Every other column's is smaller: agrees." in t, t
assert "Likely cause" not in t and "(within 0.25): agrees (7.30–7.70)" in t, t
assert "(within 20%): agrees (ℓ = 20: 1.15–1.15 against 1; ℓ = 40: 0.55–0.59 against 0.5)" in t, t
assert "(a ratio of 1 within 0.1): agrees (0.930–0.980;" in t, t
rows[3] = r(40, 0.09, 0.33, 7.9, 0.61, 0.85, 0.5)
t = pr.settled_reading(rows)
assert "Every other column's is smaller: disagrees (ℓ = 40, φ0 = 0.09: 0.330 lie above it)." in t, t
assert "Likely cause: the ℓ = 40 columns' excess compaction (Table 1): their order parameter rises with it " \
       "(0.240 at 30.0%, 0.330 at 50.0%)" in t, t
assert "(within 0.25): disagrees" in t and "(within 20%): disagrees" in t and "within 0.1): disagrees" in t, t
assert pr.settled_reading([]) == ""
PY
  # settled_line: a Figs. 2/3 column beside the Table 1 row of the same l, phi0 and mu gives the
  # relative difference phi_T1/phi - 1 = 0.1428/0.1422 - 1 = +0.42 %; another mu finds no row.
  "$py" - "$src/scripts" <<'PY' || fail "settled_line does not compare a column with its Table 1 row"
import sys
from types import SimpleNamespace as NS
sys.path.insert(0, sys.argv[1])
import paper_report as pr
def pt(pid, mu, phi, dt):
    st = dict(phi_settled=phi, compaction=phi / 0.1 - 1, stop="rest", end_time=6054.0)
    return NS(id=pid, l=40.0, phi0=0.1, mu=mu, dt=dt, stages=dict(settle=st))
line = pr.settled_line([pt("a", 0.1, 0.1422, 0.02), pt("b", 0.04, 0.1481, 0.02)],
                       [pt("t1", 0.1, 0.1428, 0.01)])[0]
assert "μ = 0.1: φ_f = 0.1422, compaction 42.2% (rest at t = 6054, dt = 0.02); Table 1's t1 (dt = 0.01): " \
       "0.1428, 0.4% apart; μ = 0.04: φ_f = 0.1481" in line, line
assert line.count("Table 1's") == 1, line
assert pr.settled_line([NS(id="c", mu=0.1, stages={})], []) == []
PY
  # scan_reading: the paper's stability statements beside mu_c.csv rows. l = 0.1 collapsing at
  # every mu agrees; l = 20 at mu_c = 0.25 lies in the paper's (0.1, 0.4], at 0.5 outside it; the
  # order in l (mu_c(10) > mu_c(20) > mu_c(40)) and l = 40's bracket come from reproduction.py.
  "$py" - "$src/scripts" <<'PY' || fail "scan_reading misreads the scan"
import sys
sys.path.insert(0, sys.argv[1])
import paper_report as pr
def row(l, mu_c, flag="", mu_max="1"):
    return dict(l=str(l), mu_c=str(mu_c), mu_c_lo="nan", mu_c_hi="nan", mu_left="nan", mu_right="nan",
                mu_min="0.02", mu_max=mu_max, flag=flag, err_method="")
text = "\n".join(pr.scan_reading([row(40, 0.05), row(0.1, "nan", "always_collapses"), row(20, 0.25)]))
assert "ℓ = 0.1: the paper's near-spheres collapse at every μ. Here: every μ up to 1 collapses" in text, text
assert "— agrees." in text and "ℓ = 20: " in text and "μ_c = 0.250 — inside that bracket." in text, text
assert "μ_c(20) = 0.25 lies above μ_c(40) = 0.05" in text and "μ_c decreases with ℓ" in text, text
assert "ℓ = 40: the paper's μ_c lies between 0.04" in text and "was not run" not in text, text
text = "\n".join(pr.scan_reading([row(20, 0.5), row(0.1, 0.2)]))
assert "**outside that bracket**" in text and "**does not agree**" in text, text
PY
  # fig4_fout.f_series: a run's collapse_nout.csv (f every nout_interval) before the analysed
  # frames' coarser fout.csv; an analysis dir alone falls back to fout.csv.
  mkdir -p "$tmp/fser/analysis"
  printf 'step,time,stage_time,n_out,f\n0,100,0,0,0\n5,110,10,3,0.3\n' >"$tmp/fser/collapse_nout.csv"
  printf 'time,n,n_out,f\n0,10,0,0\n500,10,5,0.5\n' >"$tmp/fser/analysis/fout.csv"
  "$py" - "$src/scripts/plots" "$tmp/fser" <<'PY' || fail "fig4_fout.f_series does not prefer collapse_nout.csv"
import os, sys
sys.path.insert(0, sys.argv[1])
import fig4_fout
assert fig4_fout.f_series(sys.argv[2]) == ([0.0, 10.0], [0.0, 0.3])
assert fig4_fout.f_series(os.path.join(sys.argv[2], "analysis")) == ([0.0, 500.0], [0.0, 0.5])
PY
else
  echo "skip: $py lacks matplotlib or numpy"
fi
echo "ok"
