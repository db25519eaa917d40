#!/usr/bin/python3
"""The paper at its own size (issue 27): the report, from results/paper/ alone.

`scripts/paper_campaign.py report [--doc]` calls report() below. It reads only the committed files
of each point (summary.json, collapse_nout.csv, analysis/: see paper_campaign.py), so it runs on
any machine that has the repository. Its figures are drawn by the figure scripts of
scripts/plots/ (the ones `rodpile analyze` uses) over a temporary copy of the points' analysis
files with the gzipped ones unpacked, and written to results/paper/figs/. The scan's f(mu) and
mu_c(l) come from `rodpile sweep --aggregate` (results/paper/scan/).

Output: results/paper/report.md (image paths relative to results/paper/); with --doc also
docs/reproduction.md, the same text with paths relative to docs/, followed by the quick
reduced-size report (docs/reproduction-reduced.md, `bash scripts/reproduction.sh`) as its second
section.
"""
import csv
import glob
import gzip
import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import paper_campaign as pc  # noqa: E402
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "plots"))
import plotlib  # noqa: E402  (the figure scripts' helpers: the frames of an analysis dir)
from run_layer import f_at, stages  # noqa: E402  (summary.json by the code base's one rule, src/run)
from paper_numbers import (PAPER_END_PER_ROD, PAPER_FIG11_MU, PAPER_L20_COLLAPSES_MU,  # noqa: E402
                           PAPER_L20_STANDS_MU, PAPER_L40_COLLAPSES_MU, PAPER_L40_STANDS_MU, PAPER_ORDER_L40,
                           PAPER_SIDE_TOP, PAPER_T_INTERMEDIATE, PAPER_T_LATE, PAPER_TABLE1, PAPER_THRESHOLD)
from reproduction import mu_c_reading  # noqa: E402  (the reduced report's reading of mu_c, shared)

PY = "/usr/bin/python3"  # Debian's, with matplotlib and numpy (the figure scripts need them)
PLOTS = os.path.join(pc.REPO, "scripts", "plots")
TOP_BAND = (0.7, 0.9)  # h/h_max band "towards the upper end" of the paper's side contacts (Fig. 7)
FIT_BAND = (0.1, 0.9)  # h/h_max range of the force and pressure comparison of Fig. 9
SMALL_SLIDING = 0.2    # f_sl below this counts as the paper's "very small fraction" (Fig. 12)
# The settled columns' readings (Figs. 6, 7, 9): the paper's numbers are approximate ("approx.",
# read off its figures), so each is read within a tolerance: the order parameter OP_TOL absolute,
# the side contacts SIDE_TOL beyond the ends of their range, the end contacts END_TOL relative,
# the pressure ratio P_TOL from 1.
OP_TOL = 0.05
SIDE_TOL = 0.25
END_TOL = 0.2
P_TOL = 0.1
TOP_PART = 0.8         # Fig. 12's "upper part": contacts at z - z0 >= TOP_PART of the highest contact bin
T_FIG10 = 300.0        # Fig. 10 caption: the l = 10 column at t = 300
# Fig. 10's zones, as fractions of the settled column's height H: the upper and lower thirds of
# the column (by each rod's height before the collapse) and the base (its height now) below
# BASE_H H, in the middle half of the old box (the paper's stagnant zone) or outside the box;
# a median strain ratio below ZONE_RATIO counts as the paper's "nearly undeformed" / "stagnant".
BASE_H = 0.1
ZONE_RATIO = 0.5
# Fig. 11's reading of the centres of mass between t = 1000 and t = 20000: a rod that moved less
# than STILL_D "hardly moves"; the column's lower part is "solid" when at least SOLID_FRAC of its
# rods (inside the old box, lower third by height at t = 1000) hardly move; rods "fall mainly from
# the top" when at least TOP_SHARE of the rods that moved started in the column's upper third.
# At the lowest mu the paper's "core part of the remaining column" stands when the middle half of
# the old box keeps at least CORE_FRAC of its settled height at t = 20000 (core_height, by the
# CORE_Q quantile of the centres' heights, so that a few rods on top do not count).
STILL_D = 1.0     # [d]
SOLID_FRAC = 0.9
TOP_SHARE = 0.5
CORE_FRAC = 0.5
CORE_Q = 0.95


# ------------------------------------------------------------------------------------------------
# Reading a point.

class Point:
    """A done point: its summary, config values and committed files."""

    def __init__(self, p, results):
        self.p, self.id, self.group = p, p["id"], p["group"]
        self.dir = os.path.join(results, p["id"])
        self.summary = pc.read_json(os.path.join(self.dir, "summary.json")) or {}
        cfg = self.summary.get("config", {})
        self.l = cfg.get("system", {}).get("length", math.nan)
        self.phi0 = cfg.get("system", {}).get("phi0", math.nan)
        self.mu = cfg.get("contact", {}).get("mu", math.nan)
        self.dt = cfg.get("integration", {}).get("dt", math.nan)
        self.stages = stages(self.summary)

    def frame(self, t=None, name=None):
        """(name, time, scalars) of the kept analysis frame nearest t (the settled one left out),
        or of the frame named; None if none (plotlib.frame_dirs: the frames of an analysis dir)."""
        adir = os.path.join(self.dir, "analysis")
        if not os.path.isdir(adir):
            return None
        dirs = [d for d in plotlib.frame_dirs(adir)
                if (os.path.basename(d) == name if name is not None else os.path.basename(d) != "settled")]
        if not dirs:
            return None

        def dist(d):
            ft = plotlib.frame_time(d)
            return math.inf if math.isnan(ft) else abs(ft - t)
        best = dirs[0] if name is not None else min(dirs, key=dist)
        sj = pc.read_json(os.path.join(best, "summary.json")) or {}
        return os.path.basename(best), sj.get("time", math.nan), sj.get("scalars", {})

    def csv(self, frame, name):
        path = os.path.join(self.dir, "analysis", frame, name)
        if os.path.exists(path + ".gz"):
            fh = gzip.open(path + ".gz", "rt")
        elif os.path.exists(path):
            fh = open(path)
        else:
            return None
        with fh:
            rows = list(csv.DictReader(fh))
        return {k: np.array([float(r[k]) if r[k] not in ("", "nan") else math.nan for r in rows])
                for k in (rows[0].keys() if rows else [])}

    def collapse_time(self):
        """How long the collapse ran [tau after the walls go] (stage end_time is the run's clock)."""
        c, st = self.stages.get("collapse", {}), self.stages.get("settle", {})
        return c.get("end_time", math.nan) - st.get("end_time", 0.0)

    def f_at(self, t):
        """f at collapse time t (run_layer.f_at over collapse_nout.csv); nan without a sample."""
        path = os.path.join(self.dir, "collapse_nout.csv")
        if not os.path.exists(path):
            return math.nan
        with open(path) as fh:
            f = f_at([(float(r["stage_time"]), float(r["f"])) for r in csv.DictReader(fh)], t)
        return math.nan if f is None else f


def done(points, results, group):
    out = []
    for p in points:
        if p["group"] != group:
            continue
        s = pc.read_json(os.path.join(results, p["id"], "summary.json"))
        if s and s.get("status") == "done":
            out.append(Point(p, results))
    return out


def band_mean(x, y, w, band):
    """Weighted mean of y over the bins with band[0] <= x < band[1] (weights w; nan skipped)."""
    m = (x >= band[0]) & (x < band[1]) & np.isfinite(y) & np.isfinite(w) & (w > 0)
    return float(np.sum(y[m] * w[m]) / np.sum(w[m])) if m.any() else math.nan


def fmt(x, nd=3):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}f}"


# ------------------------------------------------------------------------------------------------
# Figures: the figure scripts over a staged copy of the points' analysis files.

class Figures:
    """Draws each figure only when its inputs changed: figs/inputs.json keeps, per PNG, a SHA-256
    over what the figure script reads (the script and the other figure scripts' sources, its
    arguments, and each point's id, analysis files and collapse_nout.csv, in order). A figure whose
    key matches is kept as it is; at the end of a report the figures it did not name are removed,
    so figs/ holds exactly this report's figures."""
    KEYS = "inputs.json"

    def __init__(self, results):
        self.out = os.path.join(results, "figs")
        self.tmp = tempfile.mkdtemp(prefix="rodpile_paper_report_")
        os.makedirs(self.out, exist_ok=True)
        self.old = pc.read_json(os.path.join(self.out, self.KEYS)) or {}
        self.keys = {}  # png -> key of the figures this report shows

    def stage(self, pt):
        """A run-like directory with pt's figure inputs (figure_inputs), gzipped ones unpacked."""
        dst = os.path.join(self.tmp, pt.id)
        if os.path.isdir(dst):
            return dst
        for f in figure_inputs(pt):
            o = os.path.join(dst, os.path.relpath(f, pt.dir))
            os.makedirs(os.path.dirname(o), exist_ok=True)
            if f.endswith(".gz"):
                with gzip.open(f, "rb") as fi, open(o[:-3], "wb") as fo:
                    shutil.copyfileobj(fi, fo)
            else:
                shutil.copy2(f, o)
        return dst

    def draw(self, script, pts, png, *extra):
        """Runs scripts/plots/<script> over the points; returns the PNG's name or None."""
        if not pts:
            return None
        out = os.path.join(self.out, png)
        key = figure_key(script, pts, extra)
        if self.old.get(png) == key and os.path.exists(out):
            self.keys[png] = key
            return png
        cmd = [PY, os.path.join(PLOTS, script)] + [self.stage(pt) for pt in pts] + ["-o", out] + list(extra)
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0 or not os.path.exists(out):
            print(f"report: {script} failed: {(r.stderr or r.stdout).strip()[-400:]}", file=sys.stderr)
            return None
        self.keys[png] = key
        return png

    def linked(self, rel, script, pts, png, caption, *extra):
        """Markdown lines showing the figure drawn by draw(), or none if it could not be drawn."""
        name = self.draw(script, pts, png, *extra)
        return [f"![{caption}]({rel(os.path.join(self.out, name))})", ""] if name else []

    def finish(self):
        """After a complete report: figures it did not show are removed, the keys written."""
        for name in os.listdir(self.out):
            if name != self.KEYS and name not in self.keys:
                os.remove(os.path.join(self.out, name))
        path = os.path.join(self.out, self.KEYS)
        with open(path + ".tmp", "w") as fh:
            json.dump(dict(sorted(self.keys.items())), fh, indent=1)
            fh.write("\n")
        os.replace(path + ".tmp", path)

    def close(self):
        shutil.rmtree(self.tmp, ignore_errors=True)


def figure_inputs(pt):
    """The files of a point that its figures read, sorted: every analysis file but the PNGs, and
    its collapse_nout.csv (f every nout_interval, for f(t)) if it has one."""
    files = []
    for root, _, names in os.walk(os.path.join(pt.dir, "analysis")):
        files += [os.path.join(root, n) for n in names if not n.endswith(".png")]
    nout = os.path.join(pt.dir, "collapse_nout.csv")
    return sorted(files + ([nout] if os.path.exists(nout) else []))


def figure_key(script, pts, extra):
    """SHA-256 (hex) over everything a figure script reads: the sources of scripts/plots/*.py
    (the script and the helpers it imports), the script's name and arguments, and per point its
    id and the names and bytes of its figure_inputs."""
    h = hashlib.sha256()

    def add(tag, data):
        h.update(tag.encode() + b"\0" + str(len(data)).encode() + b"\0")
        h.update(data)
    for f in sorted(glob.glob(os.path.join(PLOTS, "*.py"))):
        with open(f, "rb") as fh:
            add("source " + os.path.basename(f), fh.read())
    add("script", script.encode())
    add("args", "\0".join(map(str, extra)).encode())
    for pt in pts:
        add("point", pt.id.encode())
        for f in figure_inputs(pt):
            with open(f, "rb") as fh:
                add("file " + os.path.relpath(f, pt.dir), fh.read())
    return h.hexdigest()


# ------------------------------------------------------------------------------------------------
# Sections. Each returns markdown lines; `rel` turns a path under results/paper/ into a link.

def parked_summary(res):
    """The summary.json of a parked run (resume/summary.json.gz), or None."""
    try:
        with gzip.open(os.path.join(res, "resume", "summary.json.gz"), "rt") as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def section_status(points, results):
    lines = ["| point | state | CPU-h | engine | result |", "|---|---|---|---|---|"]
    classes = pc.engine_classes(results)
    done_h = left_h = 0.0
    for p in points:
        res = os.path.join(results, p["id"])
        s = pc.read_json(os.path.join(res, "summary.json"))
        st = pc.state(p, None, results)  # from the results alone
        used, left = pc.hours(p, st, s, None, results)
        done_h += used
        left_h += left
        if st == "failed":
            st = "blew up"
        es = s or (parked_summary(res) if st == "parked" else None)  # a parked run's engines so far
        eng = pc.engines_of(es) if es else []
        rec = pc.read_json(os.path.join(res, pc.POINT_FILE))
        parent = (rec or {}).get("branched_from")  # started from another point's end: its engines too
        if parent:
            eng = [e for e in parent.get("engines", []) if e not in eng] + eng
        flag = " †" if pc.distinct_engines(eng, classes) > 1 else ""
        sep = " ≡ " if len(eng) > 1 and not flag else ", "
        if st == "done" and rec and rec.get("fingerprint") != pc.fingerprint(p):
            flag += " ‡"
        result = ""
        if st == "done":
            sts = stages(s)
            parts = []
            if "settle" in sts:
                parts.append(f"phi_settled = {sts['settle'].get('phi_settled', math.nan):.4f}, "
                             f"compaction = {sts['settle'].get('compaction', math.nan):.3f}")
            if "collapse" in sts:
                c = sts["collapse"]
                t_c = c.get("end_time", math.nan) - sts.get("settle", {}).get("end_time", 0.0)
                parts.append(f"f = {c.get('f', math.nan):.4f} at t = {t_c:.0f} after the walls went "
                             f"({c.get('stop', '?')})")
            result = "; ".join(parts) + (f" (from {parent['point']}'s end)" if parent else "")
        lines.append(f"| {p['id']} | {st} | {used:.2f} | {sep.join(eng)}{flag} | {result} |")
    lines += ["", f"CPU-hours spent on committed points: {done_h:.1f}; estimated left: {left_h:.1f} "
              "(one core of the 2-core development machine).", ""]
    return lines


def jamming_density(jam_dir, protocol, l):
    """Mean phi_J over the seeds of results/jamming/<protocol>_l<l>_s*.json (scripts/jamming_curve.py:
    the protocol's practical jamming density), or nan when there are none."""
    vals = []
    for path in sorted(glob.glob(os.path.join(jam_dir, f"{protocol}_l{l:g}_s*.json"))):
        j = pc.read_json(path) or {}
        if isinstance(j.get("phi_J"), (int, float)):
            vals.append(float(j["phi_J"]))
    return sum(vals) / len(vals) if vals else math.nan


def a1_compaction(base_dir, l, phi0):
    """The settle compactions of the calibration's baseline runs at this l and phi0 with mu = 0.1
    (a = 1, N = 6144: results/calibration/baseline/l<l>_mu0.1_phi<phi0>_seed*/summary.json)."""
    out = []
    for d in sorted(glob.glob(os.path.join(base_dir, f"l{l:g}_mu0.1_phi{phi0:g}_seed*"))):
        st = stages(pc.read_json(os.path.join(d, "summary.json")) or {}).get("settle", {})
        if isinstance(st.get("compaction"), (int, float)):
            out.append(float(st["compaction"]))
    return out


def pct(x):
    """x as a percentage with one decimal and a true minus sign."""
    return f"{100 * x:.1f}%".replace("-", "−")


def compaction(phi0, phi):
    """Table 1's relative compaction phi / phi0 - 1 (analysis::compaction in src/analysis/packing.hpp)."""
    return phi / phi0 - 1.0


def load_free_fit(lo, hi, rods, overlap, phi, n, band=FIT_BAND):
    """The settled column's volume fraction extrapolated to zero load, from its height profile.

    Slab k (h/h_max in [lo_k, hi_k)) holds n_k rod centres, so its volume fraction is
    phi_k = phi (n_k / n) / (hi_k - lo_k), with phi = n v_p / (A h_max) the column's (the paper's
    convention). Its mean rod-rod overlap delta_k = f_n / k_n grows with the weight above (Hookean
    contacts). A straight line phi_k = phi_load_free + s delta_k, least squares over the slabs that
    lie inside band weighted by n_k, gives at delta = 0 the packing the column would have with
    rigid contacts. Returns (phi_load_free, s, slabs used), or None with fewer than 3 slabs or no
    spread in delta."""
    lo, hi, rods, overlap = (np.asarray(a, dtype=float) for a in (lo, hi, rods, overlap))
    m = (lo >= band[0] - 1e-12) & (hi <= band[1] + 1e-12) & (rods > 0) & np.isfinite(overlap)
    if m.sum() < 3 or not (n > 0 and phi > 0) or np.ptp(overlap[m]) == 0:
        return None
    x, w = overlap[m], rods[m]
    y = phi * (rods[m] / n) / (hi[m] - lo[m])
    xm, ym = np.sum(w * x) / np.sum(w), np.sum(w * y) / np.sum(w)
    sxx = np.sum(w * (x - xm) ** 2)
    slope = float(np.sum(w * (x - xm) * (y - ym)) / sxx)
    return float(ym - slope * xm), slope, int(m.sum())


def load_free_phi(pt, band=FIT_BAND):
    """load_free_fit over a done point's settled frame (contacts_profile.csv: rods per slab by centre;
    forces_profile.csv: mean overlap per slab; the same h/h_max slabs), or None."""
    fr = pt.frame(name="settled")
    cp, fp = pt.csv("settled", "contacts_profile.csv"), pt.csv("settled", "forces_profile.csv")
    if not fr or not cp or not fp or len(cp["h_over_hmax_lo"]) != len(fp["h_over_hmax_lo"]) \
            or not np.allclose(cp["h_over_hmax_lo"], fp["h_over_hmax_lo"]):
        return None
    sc = fr[2]
    return load_free_fit(cp["h_over_hmax_lo"], cp["h_over_hmax_hi"], cp["rods"], fp["overlap_mean"],
                         sc.get("phi", math.nan), sc.get("N", math.nan), band)


def table1_matches(pts, l, phi0):
    """The done points of one Table 1 row (its l and phi0)."""
    return [pt for pt in pts if abs(pt.l - l) < 1e-9 and abs(pt.phi0 - phi0) < 1e-9]


def table1_rows(pts, phi_j):
    """Each row of the paper's Table 1 with what the report says of it, gathered once: its done point
    (or None), the settle stage, our phi0/phi_J, and for a done row the zero-load fit (load_free_phi)
    and the settled column's mean overlap."""
    rows = []
    for l, phi0, phi_f, comp in PAPER_TABLE1:
        m = table1_matches(pts, l, phi0)
        pt = m[0] if m else None
        st = pt.stages.get("settle", {}) if pt else {}
        done = "compaction" in st
        rows.append(dict(l=l, phi0=phi0, phi_f=phi_f, comp=comp, pt=pt, st=st,
                         c=st["compaction"] if done else None, fit=load_free_phi(pt) if done else None,
                         rel=phi0 / phi_j[l] if phi_j[l] > 0 else math.nan,
                         ov=(pt.frame(name="settled") or (None, None, {}))[2].get("overlap_mean") if done else None))
    return rows


def section_table1(pts, jam_dir=None, a1_dir=None):
    """Table 1 and its reading. jam_dir: results/jamming (the protocol's phi_J); a1_dir: the
    calibration's a = 1 baseline runs (results/calibration/baseline); either may be None."""
    lines = ["## Table 1: compaction during settling (a = 3, N = 18432, μ = 0.1)", "",
             "φ_f = N v_p/(L_x L_y h_max) as in the paper (h_max: the centre of the topmost rod above the "
             "floor); the settle ends at rest (the strict criterion) or, for a column that keeps creeping, at "
             "the creep plateau (docs/config.md), and the table says which and when. φ0/φ_J: how close the "
             "prepared packing is to the jamming density φ_J of our prepare protocol (compress; "
             "results/jamming, docs/validation.md §5); the paper chose its φ0 'close to the (frictionless) "
             "jamming density of the particular ℓ' of its own protocol.", "",
             "| ℓ | φ0 | φ0/φ_J (ours) | φ_f (paper) | φ_f (ours) | compaction (paper) | compaction (ours) | "
             "settle ended | largest overlap [d] |", "|---|---|---|---|---|---|---|---|---|"]
    phi_j = {l: jamming_density(jam_dir, "compress", l) if jam_dir else math.nan for l, _, _, _ in PAPER_TABLE1}
    rows = table1_rows(pts, phi_j)
    for r in rows:
        st = r["st"]
        ov = (pc.read_json(os.path.join(r["pt"].dir, "overlaps.json")) or {}).get("settle", math.nan) \
            if r["pt"] else math.nan
        end = f"{st.get('stop', '?')} at t = {st.get('end_time', math.nan):.0f}" if st else "–"
        lines.append(f"| {r['l']} | {r['phi0']:.2f} | {fmt(r['phi0'] / phi_j[r['l']], 2)} | {r['phi_f']:.3f} | "
                     f"{fmt(st.get('phi_settled', math.nan), 4)} | {100 * r['comp']:.1f}% | "
                     f"{(fmt(100 * r['c'], 1) + '%') if r['c'] is not None else '–'} | {end} | {fmt(ov, 3)} |")
    for pt in pts:  # done points the paper's table has no row for
        if not any(table1_matches([pt], l, phi0) for l, phi0, _, _ in PAPER_TABLE1):
            st = pt.stages.get("settle", {})
            lines.append(f"| {pt.l:g} | {pt.phi0:.2f} | – | (not in the paper) | {fmt(st.get('phi_settled', math.nan), 4)} | – | "
                         f"{fmt(100 * st.get('compaction', math.nan), 1)}% | {st.get('stop', '?')} at "
                         f"t = {st.get('end_time', math.nan):.0f} | – |")
    lines.append("")
    if not pts:
        lines += ["Not available yet: no Table 1 point is done (`scripts/paper_campaign.py run --group table1`).", ""]
        return lines
    if not any(r["st"] for r in rows):
        return lines
    done = [r for r in rows if r["c"] is not None]
    diffs = [f"ℓ = {r['l']}, φ0 = {r['phi0']:.2f}: {100 * r['c']:.1f}% against {100 * r['comp']:.1f}% "
             f"({'+' if r['c'] >= r['comp'] else '−'}{abs(100 * (r['c'] - r['comp'])):.1f} points)" for r in done]
    lines += ["Ours against the paper's compaction: " + "; ".join(diffs) + ".", ""]
    free = []
    for r in done:
        if r["fit"]:
            c0 = compaction(r["phi0"], r["fit"][0])
            free.append(f"ℓ = {r['l']}, φ0 = {r['phi0']:.2f}: φ = {r['fit'][0]:.4f}, compaction {pct(c0)} (the "
                        f"overlaps account for {100 * (r['c'] - c0):.1f} of its {100 * r['c']:.1f} points)")
    if free:
        lines += [f"At zero load (slab φ against the slab's mean overlap, a straight line over h/h_max in "
                  f"[{FIT_BAND[0]}, {FIT_BAND[1]}) extrapolated to no overlap; scripts/paper_report.py "
                  "load_free_fit): " + "; ".join(free) + ". The soft Hookean contacts (k_n = 1) under the "
                  "column's weight compact each column; how much the paper's columns owe to them it does not say.",
                  ""]
    lines += table1_reading(done, phi_j, a1_dir)
    return lines


def table1_reading(done, phi_j, a1_dir):
    """Where our compaction is off the paper's by more than a quarter of it (at least 2 points),
    the likely causes, from the numbers: the start's distance to our protocol's jamming density
    against that of the rows that agree, the a = 1 value of the same column, and the split of the
    compaction into the packing's own and the overlaps' share (load_free_phi); then, once for all
    such rows, what the agreeing rows owe to their overlaps and how the load-free packing of one
    l follows phi0 against the paper's phi_f. done: the done rows of table1_rows."""
    def tol(comp):
        return max(0.02, 0.25 * comp)
    close = [r for r in done if abs(r["c"] - r["comp"]) <= tol(r["comp"])]
    off = [r for r in done if abs(r["c"] - r["comp"]) > tol(r["comp"])]
    if not off:
        return ["Every done row agrees with the paper's compaction within a quarter of it (or 2 points).", ""]

    def name(r):
        return f"ℓ = {r['l']}, φ0 = {r['phi0']:.2f}"
    out = ["Reading:", ""]
    softness = []  # off rows that would agree at zero load
    for r in off:
        l, phi0, c, comp = r["l"], r["phi0"], r["c"], r["comp"]
        text = (f"* {name(r)}: {pct(c)} against the paper's {pct(comp)}. This column starts at "
                f"φ0/φ_J = {fmt(r['rel'], 2)} of our compress protocol's jamming density (φ_J = {fmt(phi_j[l], 3)})")
        if close:
            text += (", where the rows that agree start at " +
                     ", ".join(f"{fmt(q['rel'], 2)} ({name(q)})" for q in close))
        text += (": a packing further below jamming has more room to compact, and the paper chose each φ0 close to "
                 "the jamming density of its own protocol. ")
        a1 = a1_compaction(a1_dir, l, phi0) if a1_dir else []
        if a1:
            c1 = sum(a1) / len(a1)
            text += (f"The same ℓ, φ0 and μ at a = 1 (N = 6144, the calibration's baseline, results/calibration) "
                     f"compacts by {pct(c1)} ({len(a1)} seeds), "
                     + ("close to the paper's a = 3 value: our excess comes with the threefold height and weight "
                        "of the a = 3 column. " if abs(c1 - comp) <= tol(comp) else
                        f"against the paper's {pct(comp)} at a = 3. "))
        if r["ov"] is not None:
            text += f"The settled column's mean rod–rod overlap is {r['ov']:.3f} d. "
        if r["fit"]:
            c0 = compaction(phi0, r["fit"][0])
            text += (f"At zero load it would hold φ = {r['fit'][0]:.4f}: the overlaps give {100 * (c - c0):.1f} of "
                     f"its {100 * c:.1f} points, the packing itself {pct(c0)}, against the paper's {pct(comp)} "
                     f"(φ_f = {r['phi_f']:.3f}): ")
            if abs(c0 - comp) <= tol(comp):
                text += "without the overlaps it would agree with the paper."
                softness.append(r)
            elif c0 > comp:
                text += "a rigid column of ours would still compact more than the paper's."
            else:
                text += "a rigid column of ours would compact less than the paper's."
        out.append(text)
    out.append("")
    agree = [q for q in close if q["fit"]]
    if softness and agree:
        out += ["The rows that agree do so with their overlaps included (at zero load they would compact by "
                + ", ".join(f"{pct(compaction(q['phi0'], q['fit'][0]))} against {pct(q['comp'])} ({name(q)})"
                            for q in agree)
                + f"). {' and '.join(name(r) for r in softness)} carr{'ies' if len(softness) == 1 else 'y'} the larger "
                "load per contact of the long rods' sparse packing (mean overlap "
                + ", ".join(f"{r['ov']:.3f} d" for r in softness) + " against "
                + ", ".join(f"{q['ov']:.3f} d" for q in agree if q["ov"] is not None)
                + "). With one k_n/(m g) for every ℓ, as in our model, stiffer contacts would bring "
                + ("that row" if len(softness) == 1 else "those rows")
                + " to the paper's and take the others away from it.", ""]
    for l in sorted({r["l"] for r in off}):
        rows = [r for r in close + off if r["l"] == l and r["fit"]]
        if len(rows) < 2:
            continue
        rows.sort(key=lambda r: -r["phi0"])
        ours = [r["fit"][0] for r in rows]
        theirs = [r["phi_f"] for r in rows]
        starts = ", ".join(f"{r['phi0']:.2f}" for r in rows)
        ours_s, theirs_s = ", ".join(f"{v:.4f}" for v in ours), ", ".join(f"{v:.3f}" for v in theirs)
        out += [f"ℓ = {l}, how the settled packing follows φ0 ({starts}): "
                f"ours at zero load {ours_s} (a change of {pct(ours[-1] / ours[0] - 1)}, "
                f"{fmt(min(ours) / phi_j[l], 2)}–{fmt(max(ours) / phi_j[l], 2)} of our φ_J), the paper's φ_f "
                f"{theirs_s} (a change of {pct(theirs[-1] / theirs[0] - 1)}): "
                + ("our column forgets its loose start more than the paper's does."
                   if abs(ours[-1] / ours[0] - 1) < 0.5 * abs(theirs[-1] / theirs[0] - 1) else
                   "ours follows the start as the paper's does."), ""]
    return out


def settled_line(pts, table1):
    """One sentence on the settled columns of pts (phi_f, compaction, how the settle ended); where
    Table 1 has a done row with the same l, phi0 and mu, the two settles side by side (they differ
    in dt, so this checks the time step on the settled state)."""
    parts = []
    for pt in sorted(pts, key=lambda q: -q.mu):
        st = pt.stages.get("settle", {})
        if "phi_settled" not in st:
            continue
        text = (f"μ = {pt.mu:g}: φ_f = {fmt(st['phi_settled'], 4)}, compaction {pct(st['compaction'])} "
                f"({st.get('stop', '?')} at t = {st.get('end_time', math.nan):.0f}, dt = {pt.dt:g})")
        for q in table1_matches(table1, pt.l, pt.phi0):
            qs = q.stages.get("settle", {})
            if abs(q.mu - pt.mu) < 1e-9 and "phi_settled" in qs:
                text += (f"; Table 1's {q.id} (dt = {q.dt:g}): {fmt(qs['phi_settled'], 4)}, "
                         f"{pct(qs['phi_settled'] / st['phi_settled'] - 1)} apart")
        parts.append(text)
    if not parts:
        return []
    return ["Settled columns (the paper's (A)): " + "; ".join(parts) + ".", ""]


def section_fig23(pts, fig, rel, table1=()):
    lines = ["## Figs. 2 and 3: ℓ = 40 at μ = 0.1 (stands) and μ = 0.04 (collapses), a = 3, N = 18432", ""]
    if not pts:
        return lines + ["Not available yet: neither point is done (`scripts/paper_campaign.py run --group fig23`).", ""]
    lines += settled_line(pts, table1)
    lines += [f"| μ | paper | f(t = {PAPER_T_INTERMEDIATE:g}) | f(end) | end | run-out [d] | verdict |",
              "|---|---|---|---|---|---|---|"]
    for pt in sorted(pts, key=lambda q: -q.mu):
        c = pt.stages.get("collapse", {})
        f_end = c.get("f", math.nan)
        if abs(pt.mu - PAPER_L40_STANDS_MU) < 1e-9:
            paper, ok = "stands: only a few rods slide off the top (Fig. 2)", f_end < PAPER_THRESHOLD
        elif abs(pt.mu - PAPER_L40_COLLAPSES_MU) < 1e-9:
            paper, ok = "collapses completely (Fig. 3)", f_end >= PAPER_THRESHOLD
        else:
            paper, ok = "–", None
        verdict = "–" if ok is None else ("as the paper (by f = 0.3)" if ok else "**differs** (by f = 0.3)")
        lines.append(f"| {pt.mu:g} | {paper} | {fmt(pt.f_at(PAPER_T_INTERMEDIATE), 4)} | {fmt(f_end, 4)} | "
                     f"t = {pt.collapse_time():.0f} ({c.get('stop', '?')}) | {fmt(c.get('runout', math.nan), 1)} | "
                     f"{verdict} |")
    lines += ["", "Side views coloured by cos²θ (dark red: horizontal, light yellow: vertical), as the paper's "
              "(A) after settling, (B) the intermediate stage (the frame nearest t = 1000), (C) the end:", "",
              "| μ | (A) settled | (B) intermediate | (C) final |", "|---|---|---|---|"]
    for pt in sorted(pts, key=lambda q: -q.mu):
        mid = pt.frame(PAPER_T_INTERMEDIATE)
        cells = []
        for name in ("settled", mid[0] if mid else None, "final"):
            png = os.path.join(pt.dir, "analysis", "render", f"{name}_side.png") if name else None
            cells.append(f"![{pt.id} {name}]({rel(png)})" if png and os.path.exists(png) else "–")
        lines.append(f"| {pt.mu:g} | " + " | ".join(cells) + " |")
    lines.append("")
    lines += fig.linked(rel, "fig4_fout.py", sorted(pts, key=lambda q: -q.mu), "fig2_3_fout.png", "f(t) of Figs. 2 and 3",
                        "--title", "Figs. 2 and 3 (paper): f = N_out/N of the ℓ = 40 columns, every 10 τ")
    return lines


def scan_reading(rows):
    """The paper's statements on stability beside the scan's mu_c.csv rows: those of the reduced
    report (reproduction.mu_c_reading: the order in l, l = 40's bracket), then l = 0.1, which the
    paper's near-spheres collapse at every mu, and l = 20 (0.1 < mu_c <= 0.4, from its a = 3 columns)."""
    rows = sorted(rows, key=lambda r: plotlib.num(r["l"]))
    lines = ["The paper says, and what we find:", ""] + mu_c_reading(rows)
    for r in rows:
        l, m, flag = plotlib.num(r["l"]), plotlib.num(r["mu_c"]), r.get("flag", "")
        mx = plotlib.num(r.get("mu_max", "nan"))
        if abs(l - 0.1) < 1e-9:
            ok = flag == "always_collapses"
            lines.append("* ℓ = 0.1: the paper's near-spheres collapse at every μ. Here: "
                         + (f"every μ up to {mx:g} collapses (f ≥ {PAPER_THRESHOLD:g}) — agrees." if ok else
                            f"μ_c = {fmt(m, 3)} ({flag or 'crossing'}) — **does not agree**."))
        elif abs(l - 20) < 1e-9:
            head = (f"* ℓ = 20: the paper's a = 3 column collapses at μ = {PAPER_L20_COLLAPSES_MU:g} and stands at "
                    f"{PAPER_L20_STANDS_MU:g}, so {PAPER_L20_COLLAPSES_MU:g} < μ_c ≤ {PAPER_L20_STANDS_MU:g} there. "
                    "Here (a = 1): ")
            if math.isfinite(m):
                inside = PAPER_L20_COLLAPSES_MU < m <= PAPER_L20_STANDS_MU
                lines.append(head + f"μ_c = {fmt(m, 3)} — " + ("inside that bracket." if inside else
                                                             "**outside that bracket** (the paper's is at a = 3)."))
            else:
                lines.append(head + f"no crossing (`{flag}`).")
    return lines


def section_scan(points, results, rel):
    agg = pc.scan_aggregate(points, results)
    lines = ["## Figs. 4 and 5: f(μ) and μ_c(ℓ) (a = 1, N = 6144)", ""]
    if not agg:
        return lines + ["Not available yet: no scan point is done (`scripts/paper_campaign.py run --group scan`).", ""]
    lines += ["From the done scan points by `rodpile sweep --aggregate` (results/paper/scan/). Each "
              "collapse ran to rest, to f settled (collapse.f_window) or to t = 20000: the "
              "[Campaign status](#campaign-status) table says which (its `stop`).", ""]
    lines += pc.csv_table(os.path.join(agg, "f_vs_mu.csv"), ["l", "mu", "n_runs", "f_mean", "f_sem"])
    lines += [""]
    if os.path.exists(os.path.join(agg, "mu_c.csv")):
        lines += pc.csv_table(os.path.join(agg, "mu_c.csv"), ["l", "mu_c", "mu_c_lo", "mu_c_hi", "mu_left",
                                                             "mu_right", "flag"])
        lines += [""] + scan_reading(plotlib.read_csv_rows(os.path.join(agg, "mu_c.csv"))) + [""]
    for png in ("sweep_fig4.png", "sweep_fig5.png"):
        if os.path.exists(os.path.join(agg, png)):
            lines.append(f"![{png}]({rel(os.path.join(agg, png))})")
    lines.append("")
    return lines


def section_settled(pts, fig, rel):
    """Figs. 6, 7 and 9 from the settled Table 1 columns (a = 3, mu = 0.1)."""
    lines = ["## Figs. 6, 7 and 9: the settled columns (a = 3, N = 18432, μ = 0.1)", ""]
    if not pts:
        return lines + ["Not available yet: they are drawn from the done Table 1 points.", ""]
    pts = sorted(pts, key=lambda q: (q.l, q.phi0))
    lines += ["σ_zz is compared, over h/h_max in [0.1, 0.9), with the paper's p_v = ρ_m g (h_max − h) "
              "(ρ_m = N m/(L_x L_y h_max)) and with the weight of the rods above per area (m g N_above/(L_x L_y), "
              "the force balance); docs/analysis.md defines both.", "",
              "| ℓ | φ0 | order parameter 1 − 3⟨cos²θ⟩ | side contacts per rod, h/h_max in [0.7, 0.9) | "
              "end contacts per rod | σ_zz / ρ_m g (h_max − h) | σ_zz / weight above |", "|---|---|---|---|---|---|---|"]
    rows = []
    for pt in pts:
        _, _, sc = pt.frame(name="settled") or (None, None, {})
        cp = pt.csv("settled", "contacts_profile.csv")
        pp = pt.csv("settled", "pressure_profile.csv")
        top = band_mean(cp["h_over_hmax"], cp["side_per_rod"], cp["rods"], TOP_BAND) if cp else math.nan
        ratios = []
        for ref in ("hydrostatic", "weight_above"):
            r = math.nan
            if pp:
                with np.errstate(divide="ignore", invalid="ignore"):
                    q = pp["sigma_zz"] / pp[ref]
                r = band_mean(pp["h_over_hmax"], q, np.ones_like(q), FIT_BAND)
            ratios.append(r)
        op, end = sc.get("order_parameter", math.nan), sc.get("end_per_rod", math.nan)
        lines.append(f"| {pt.l:g} | {pt.phi0:.2f} | {fmt(op)} | {fmt(top, 2)} | {fmt(end, 2)} | "
                     f"{fmt(ratios[0], 3)} | {fmt(ratios[1], 3)} |")
        rows.append(dict(l=pt.l, phi0=pt.phi0, op=op, side=top, end=end, hydro=ratios[0], weight=ratios[1],
                         compaction=pt.stages.get("settle", {}).get("compaction", math.nan)))
    lines += ["", f"The paper: order parameter {PAPER_ORDER_L40} for the ℓ = 40 column of Fig. 2A and smaller for "
              f"shorter rods; {PAPER_SIDE_TOP[0]:g}–{PAPER_SIDE_TOP[1]:g} side contacts per rod towards the upper end "
              "for every ℓ; on average " + " and ".join(f"{v:g} end contact(s) per rod at ℓ = {k}" for k, v in
                                                         sorted(PAPER_END_PER_ROD.items())) +
              "; the vertical pressure follows p_v = ρ_m g (h_max − h), independent of ℓ (a ratio of 1).", "",
              settled_reading(rows), ""]
    for script, png, cap in (("fig6_orientation.py", "fig6.png", "Fig. 6: P(cos θ) of the settled columns"),
                             ("fig7_contacts.py", "fig7.png", "Fig. 7: side and end contacts per rod versus h/h_max"),
                             ("fig9_forces.py", "fig9.png", "Fig. 9: contact forces and σ_zz versus depth")):
        lines += fig.linked(rel, script, pts, png, cap)
    return lines


def settled_reading(rows):
    """The paper's statements on the settled columns (Figs. 6, 7, 9), read on rows of dicts
    {l, phi0, op (order parameter), side (side contacts per rod in TOP_BAND), end (end contacts per
    rod), hydro (sigma_zz / rho_m g (h_max - h)), weight (sigma_zz / weight above), compaction}:
    the Fig. 2A column's (l = 40, phi0 = 0.1) order parameter PAPER_ORDER_L40 within OP_TOL; every
    other column below it; PAPER_SIDE_TOP side contacts within SIDE_TOL of the range's ends; the
    end contacts of PAPER_END_PER_ROD within END_TOL relative; the pressure ratio 1 within P_TOL.
    The tolerances stand for the paper's "approx." and numbers read off its figures."""
    def at(l, phi0):
        return [r for r in rows if abs(r["l"] - l) < 1e-9 and abs(r["phi0"] - phi0) < 1e-9]
    out = []
    a = at(40, 0.1)
    if a and not math.isnan(a[0]["op"]):
        ok = abs(a[0]["op"] - PAPER_ORDER_L40) <= OP_TOL
        out.append(f"Fig. 2A's column (ℓ = 40, φ0 = 0.10) has order parameter {PAPER_ORDER_L40:g} (within "
                   f"{OP_TOL:g}): {verdict(ok)} ({fmt(a[0]['op'])}).")
        others = [r for r in rows if r is not a[0] and not math.isnan(r["op"])]
        above = [r for r in others if r["op"] >= a[0]["op"]]
        out.append("Every other column's is smaller: " + verdict(not above if others else None) +
                   (" (" + ", ".join(f"ℓ = {r['l']:g}, φ0 = {r['phi0']:.2f}: {fmt(r['op'])}" for r in above) +
                    " lie above it)" if above else "") + ".")
        l40 = sorted((r for r in rows if abs(r["l"] - 40) < 1e-9 and not math.isnan(r["compaction"])),
                     key=lambda r: r["compaction"])
        if (not ok or above) and len(l40) >= 2 and all(q["op"] > p["op"] for p, q in zip(l40, l40[1:])):
            out.append("Likely cause: the ℓ = 40 columns' excess compaction (Table 1): their order parameter "
                       "rises with it (" + ", ".join(f"{fmt(r['op'])} at {100 * r['compaction']:.1f}%" for r in l40) +
                       "), rods tipping towards the horizontal as the loose packing settles.")
    sides = [r["side"] for r in rows if not math.isnan(r["side"])]
    if sides:
        lo, hi = PAPER_SIDE_TOP
        ok = all(lo - SIDE_TOL <= v <= hi + SIDE_TOL for v in sides)
        out.append(f"About {lo:g}–{hi:g} side contacts per rod towards the upper end for every ℓ "
                   f"(within {SIDE_TOL:g}): "
                   f"{verdict(ok)} ({fmt(min(sides), 2)}–{fmt(max(sides), 2)}).")
    ends = []
    for l, want in sorted(PAPER_END_PER_ROD.items()):
        vals = [r["end"] for r in rows if abs(r["l"] - l) < 1e-9 and not math.isnan(r["end"])]
        if vals:
            ends.append((l, want, vals))
    if ends:
        ok = all(abs(v / want - 1) <= END_TOL for _, want, vals in ends for v in vals)
        out.append(f"End contacts per rod (within {100 * END_TOL:.0f}%): {verdict(ok)} (" +
                   "; ".join(f"ℓ = {l}: {fmt(min(v), 2)}–{fmt(max(v), 2)} against {want:g}"
                             for l, want, v in ends) +
                   ").")
    hyd = [r["hydro"] for r in rows if not math.isnan(r["hydro"])]
    wt = [r["weight"] for r in rows if not math.isnan(r["weight"])]
    if hyd:
        ok = all(abs(v - 1) <= P_TOL for v in hyd)
        out.append(f"σ_zz follows ρ_m g (h_max − h) for every ℓ (a ratio of 1 within {P_TOL:g}): {verdict(ok)} "
                   f"({fmt(min(hyd), 3)}–{fmt(max(hyd), 3)}" +
                   (f"; against the weight of the rods above, the exact force balance, {fmt(min(wt), 3)}–"
                    f"{fmt(max(wt), 3)}: the formula's uniform density ρ_m is what departs from 1)" if wt else ")") +
                   ".")
    return " ".join(out)


def strain_zones(c, z0, ly):
    """Median local shear strain (strain.csv's `shear`, valid rods only) and rod count in Fig. 10's
    zones: {zone: (median, n)}. c: strain.csv's columns (arrays); z0: the floor [d]; ly: the settled
    box's y extent [d] (the box is [0, ly])."""
    ok = c["valid"] > 0
    h, h_ref = c["z"] - z0, c["z_ref"] - z0
    top = np.nanmax(h_ref[ok]) if ok.any() else math.nan
    base = h < BASE_H * top
    zones = {"upper third": h_ref >= 2.0 * top / 3.0, "lower third": h_ref < top / 3.0,
             "base, centre": base & (c["y"] > 0.25 * ly) & (c["y"] < 0.75 * ly),
             "base, outside the box": base & ((c["y"] < 0.0) | (c["y"] > ly))}
    out = {}
    for name, sel in zones.items():
        v = c["shear"][ok & sel]
        out[name] = (float(np.median(v)) if v.size else math.nan, int(v.size))
    return out


def section_fig10(pts, fig, rel):
    lines = ["## Fig. 10: local strain, ℓ = 10, μ = 0.1 (a = 3, N = 18432)", ""]
    if not pts:
        return lines + ["Not available yet (`scripts/paper_campaign.py run --group fig10`).", ""]
    pt = pts[0]
    fr = pt.frame(T_FIG10)
    c = pt.stages.get("collapse", {})
    parent = (pc.read_json(os.path.join(pt.dir, pc.POINT_FILE)) or {}).get("branched_from")
    if parent:
        lines += [f"Its prepare and settle are {parent['point']}'s (Table 1: the same keys and seed); the collapse "
                  f"went on from that run's final checkpoint (`rodpile run --branch`, which computes what a run "
                  f"from scratch does, byte for byte: tests/cli/test_paper_campaign.sh).", ""]
    lines += [f"The frame nearest the paper's t = {T_FIG10:g}: {fr[0]} (t = {fr[1]:.0f}); the collapse ended at "
              f"t = {pt.collapse_time():.0f} ({c.get('stop', '?')}) with f = {fmt(c.get('f', math.nan), 4)} "
              f"and a run-out of {fmt(c.get('runout', math.nan), 1)} d. The paper: the column fails at its base like "
              "a column of spheres, the strain concentrated in the lower part, the upper part nearly undeformed in "
              "free fall, a stagnant zone in the centre above the floor.", ""]
    c10 = pt.csv(fr[0], "strain.csv") if fr else None
    meta = pc.read_json(os.path.join(pt.dir, "analysis", "meta.json")) or {}
    if c10 and "shear" in c10 and "Ly" in meta:
        z = strain_zones(c10, plotlib.floor_z(os.path.join(pt.dir, "analysis")), meta["Ly"])
        lines += ["| zone | rods | median shear strain |", "|---|---|---|"]
        lines += [f"| {k} | {n} | {fmt(m, 3)} |" for k, (m, n) in z.items()]
        def ratio(a, b):
            return a / b if b > 0 else math.nan

        def word(r):
            return verdict(None if math.isnan(r) else r < ZONE_RATIO)
        up = ratio(z["upper third"][0], z["lower third"][0])
        st = ratio(z["base, centre"][0], z["base, outside the box"][0])
        lines += ["", f"Zones by height before the collapse (thirds of the settled column) and, for the base, "
                  f"by height now (below {BASE_H:g} of the column, in the middle half of the old box or outside "
                  f"it). Upper third over lower third: {fmt(up, 2)} — the paper's upper part nearly undeformed "
                  f"(a ratio below {ZONE_RATIO:g}): {word(up)}. Base centre over the base outside the box: "
                  f"{fmt(st, 2)} — the paper's stagnant zone (below {ZONE_RATIO:g}): {word(st)}.", ""]
    lines += fig.linked(rel, "fig10_strain.py", [pt], "fig10.png", "Fig. 10", "--time", f"{T_FIG10:g}")
    return lines


def verdict(ok):
    """A reading beside the paper's statement: ok True, False, or None (nothing to read)."""
    return "no reading" if ok is None else ("agrees" if ok else "disagrees")


def core_height(c, z0, ly):
    """How high the column stands in the middle of the old box (Fig. 11's core): the CORE_Q quantile
    of the centres' heights h = z - z0 [d] of the rods with y in the middle half of the box
    [ly/4, 3 ly/4] (c: a frame's com.csv columns; the box is y in [0, ly]); nan if none."""
    sel = (c["y"] >= 0.25 * ly) & (c["y"] <= 0.75 * ly)
    return float(np.quantile(c["z"][sel] - z0, CORE_Q)) if sel.any() else math.nan


def com_motion(a, b, z0, lx, ly):
    """How the rods inside the old box at t = 1000 moved by t = 20000 (Fig. 11): a and b are the
    two frames' com.csv columns (arrays, x periodic with period lx [d]; the box is y in [0, ly]),
    z0 the floor [d]. Thirds by height at t = 1000 of the column then (its highest rod in the box).
    Returns {zone: (rods, fraction moved less than STILL_D)} for the three thirds, and
    (movers, fraction of them from the upper third) under "moved"."""
    order_a, order_b = np.argsort(a["id"]), np.argsort(b["id"])
    if not np.array_equal(a["id"][order_a], b["id"][order_b]):
        raise ValueError("com_motion: the two frames hold different rods")
    pa = {k: a[k][order_a] for k in ("x", "y", "z")}
    pb = {k: b[k][order_b] for k in ("x", "y", "z")}
    dx = pb["x"] - pa["x"]
    dx -= lx * np.round(dx / lx)  # nearest image: x stays periodic through the collapse
    disp = np.sqrt(dx ** 2 + (pb["y"] - pa["y"]) ** 2 + (pb["z"] - pa["z"]) ** 2)
    h = pa["z"] - z0
    box = (pa["y"] >= 0.0) & (pa["y"] <= ly)
    top = float(np.max(h[box])) if box.any() else math.nan
    zones = {"lower third": box & (h < top / 3.0), "middle third": box & (h >= top / 3.0) & (h < 2.0 * top / 3.0),
             "upper third": box & (h >= 2.0 * top / 3.0)}
    out = {}
    for name, sel in zones.items():
        n = int(sel.sum())
        out[name] = (n, float(np.mean(disp[sel] < STILL_D)) if n else math.nan)
    moved = box & (disp >= STILL_D)
    n = int(moved.sum())
    out["moved"] = (n, float(np.mean(zones["upper third"][moved])) if n else math.nan)
    return out


def fig11_motion_lines(pts, refs):
    """The table and reading of com_motion for the Fig. 11 points, with the Figs. 2/3 runs (refs,
    mu = 0.1 and 0.04) beside them as the stable and collapsing ends."""
    rows = []
    for pt in sorted(pts + refs, key=lambda q: -q.mu):
        fa, fb = pt.frame(PAPER_T_INTERMEDIATE), pt.frame(PAPER_T_LATE)
        meta = pc.read_json(os.path.join(pt.dir, "analysis", "meta.json")) or {}
        ca, cb = (pt.csv(f[0], "com.csv") if f else None for f in (fa, fb))
        if not (ca and cb and fa[0] != fb[0] and "Lx" in meta and "Ly" in meta):
            continue
        z0 = plotlib.floor_z(os.path.join(pt.dir, "analysis"))
        m = com_motion(ca, cb, z0, meta["Lx"], meta["Ly"])
        cs = pt.csv("settled", "com.csv")
        core = core_height(cb, z0, meta["Ly"]) / core_height(cs, z0, meta["Ly"]) if cs else math.nan
        rows.append((pt, m, core, pt in refs))
    if not rows:
        return []
    lines = [f"How the rods inside the old box at t = {PAPER_T_INTERMEDIATE:g} moved by t = {PAPER_T_LATE:g} "
             f"(centres of mass; thirds by height at t = {PAPER_T_INTERMEDIATE:g}; \"still\": moved less than "
             f"{STILL_D:g} d):", "",
             "| μ | run | still, lower third | still, middle third | still, upper third | rods that moved | "
             f"of them from the upper third | core height, t = {PAPER_T_LATE:g} / settled |",
             "|---|---|---|---|---|---|---|---|"]
    for pt, m, core, ref in rows:
        lines.append(f"| {pt.mu:g} | {pt.id}{' (Figs. 2/3)' if ref else ''} | " +
                     " | ".join(fmt(m[z][1], 3) for z in ("lower third", "middle third", "upper third")) +
                     f" | {m['moved'][0]} | {fmt(m['moved'][1], 3)} | {fmt(core, 3)} |")
    lines += ["", "Core height: the 95th percentile of the centres' heights in the middle half of the old box "
              f"(core_height), at t = {PAPER_T_LATE:g} over the settled column's."]
    own = [(pt.mu, m, core) for pt, m, core, ref in rows if not ref]
    lines += ["", fig11_reading(own), ""]
    return lines


def fig11_reading(own):
    """The paper's four statements on its Fig. 11 panels, read on [(mu, com_motion dict, core
    height ratio)] of the Fig. 11 runs. For its panels A and B (mu = 0.08 and 0.07: the runs above
    its lowest mu) it states (1) the lower part is solid, read as at least SOLID_FRAC of the lower
    third still, and (2) rods fall mainly from the top, at least TOP_SHARE of the movers from the
    upper third; then, for its lowest mu = 0.06 (panel C), that (3) avalanches erode the column
    further, read once all three panels are in as more rods moved there than at each higher mu,
    and (4) in the final state the core of the column remains, stabilised by the deposit of the
    eroded rods: its core height (core_height) at the end at least CORE_FRAC of the settled one."""
    lowest = min(PAPER_FIG11_MU)
    solid = [(mu, m["lower third"][1]) for mu, m, _ in own
             if mu > lowest + 1e-9 and not math.isnan(m["lower third"][1])]
    top = [(mu, m["moved"][1]) for mu, m, _ in own if mu > lowest + 1e-9 and not math.isnan(m["moved"][1])]
    low = [(m, f) for mu, m, f in own if abs(mu - lowest) < 1e-9]
    eroded = core = None
    if low and all(any(abs(mu - q) < 1e-9 for mu, _, _ in own) for q in PAPER_FIG11_MU):
        eroded = all(low[0][0]["moved"][0] > m["moved"][0] for mu, m, _ in own if mu > lowest + 1e-9)
    if low and not math.isnan(low[0][1]):
        core = low[0][1] >= CORE_FRAC

    def least(vals):
        return f"lowest {fmt(min(v for _, v in vals), 3)}, at μ = {min(vals, key=lambda r: r[1])[0]:g}" \
            if vals else "–"
    moved = ", ".join(f"{m['moved'][0]} at μ = {mu:g}" for mu, m, _ in sorted(own, key=lambda r: -r[0]))
    core_at = fmt(low[0][1], 3) if low else "–"
    return (f"The paper's reading of its three panels, checked on the runs above (the Figs. 2/3 runs left out). "
            f"In panels A and B (μ above {lowest:g}) the lower part is solid, its rods hardly move (at least "
            f"{SOLID_FRAC:g} of the lower third still): "
            f"{verdict(all(v >= SOLID_FRAC for _, v in solid) if solid else None)} ({least(solid)}), and "
            f"rods fall mainly from the top (at least {TOP_SHARE:g} of the rods that moved started in the upper "
            f"third): {verdict(all(v >= TOP_SHARE for _, v in top) if top else None)} ({least(top)}). At the "
            f"lowest μ = {lowest:g} (panel C) avalanches erode the column further after "
            f"t = {PAPER_T_INTERMEDIATE:g} (more rods moved than at each higher μ; moved: {moved or '–'}): "
            f"{verdict(eroded)}. In its final state "
            f"the core of the column remains, stabilised by the deposit of the eroded rods (a core height at "
            f"t = {PAPER_T_LATE:g} of at least {CORE_FRAC:g} of the settled one): {verdict(core)} ({core_at}).")


def section_fig11(pts, fig, rel, refs=()):
    lines = ["## Fig. 11: ℓ = 40 near μ_c, centres of mass at t = 1000 and t = 20000 (a = 3, N = 18432)", ""]
    if not pts:
        return lines + ["Not available yet (`scripts/paper_campaign.py run --group fig11`).", ""]
    pts = sorted(pts, key=lambda q: -q.mu)
    lines += ["| μ | f(t = 1000) | f(t = 20000) | end | run-out [d] |", "|---|---|---|---|---|"]
    for pt in pts:
        c = pt.stages.get("collapse", {})
        lines.append(f"| {pt.mu:g} | {fmt(pt.f_at(PAPER_T_INTERMEDIATE), 4)} | {fmt(pt.f_at(PAPER_T_LATE), 4)} | "
                     f"t = {pt.collapse_time():.0f} ({c.get('stop', '?')}) | {fmt(c.get('runout', math.nan), 1)} |")
    missing = [m for m in PAPER_FIG11_MU if not any(abs(pt.mu - m) < 1e-9 for pt in pts)]
    lines += ["", "The paper's panels: μ = " + ", ".join(f"{m:g}" for m in PAPER_FIG11_MU) +
              (f" (not done yet: μ = {', '.join(f'{m:g}' for m in missing)})" if missing else "") + ".", ""]
    lines += fig11_motion_lines(pts, list(refs))
    low = [pt for pt in pts if abs(pt.mu - min(PAPER_FIG11_MU)) < 1e-9]
    f_low = low[0].stages.get("collapse", {}).get("f", math.nan) if low else math.nan
    if f_low >= PAPER_THRESHOLD:
        lines += [f"μ = {low[0].mu:g} ends at f = {fmt(f_low, 3)}, above the f = {PAPER_THRESHOLD:g} line of Figs. 4 "
                  f"and 5: by that count it has collapsed, its eroded rods having left the old box, whatever its "
                  f"core does; the paper gives no f for its panel C.", ""]
    lines += fig.linked(rel, "fig11_com.py", pts, "fig11.png", "Fig. 11", "--times", f"{PAPER_T_INTERMEDIATE:g}",
                        f"{PAPER_T_LATE:g}")
    return lines


def sliding_parts(c, key):
    """Fig. 12's fraction `key` (sliding_fraction: at the cap; slipping_fraction) of a frame's
    sliding_z.csv columns c, contact-weighted over the whole column, its upper part (bins whose
    centre z - z0 is at least TOP_PART of the highest bin with contacts) and the part below:
    {"all", "upper", "below"}, nan where a part has no contacts."""
    n = np.nan_to_num(c["contacts"])
    v = np.nan_to_num(c[key])
    top = float(np.max(c["z"][n > 0])) if (n > 0).any() else math.nan
    up = c["z"] >= TOP_PART * top

    def mean(sel):
        return float(np.sum(v[sel] * n[sel]) / np.sum(n[sel])) if np.sum(n[sel]) > 0 else math.nan
    return {"all": mean(np.ones_like(up)), "upper": mean(up), "below": mean(~up)}


def fig12_reading(rows):
    """The paper's three statements on Fig. 12, read on [(mu, f at the end, sliding_parts of the
    at-cap flag, sliding_parts of the slipping fraction)] of its columns: (1) the stable columns
    (f < PAPER_THRESHOLD) have a very small fraction of sliding contacts, read below their upper
    part (the paper names the upper part apart) as under SMALL_SLIDING; (2) the fraction increases
    with decreasing mu (whole columns, strictly); (3) in the upper part of every column many
    contacts slide, read as more than below. Where (1) fails, the stable columns it fails on are named with their f and slipping fraction."""
    rows = sorted(rows, key=lambda r: -r[0])
    stable = [(mu, p["below"]) for mu, f, p, _ in rows if f < PAPER_THRESHOLD and not math.isnan(p["below"])]
    small = all(v < SMALL_SLIDING for _, v in stable) if stable else None
    whole = [p["all"] for _, _, p, _ in rows]
    rises = all(b > a for a, b in zip(whole, whole[1:])) if len(whole) >= 2 else None
    parts = [(mu, p) for mu, _, p, _ in rows if not (math.isnan(p["upper"]) or math.isnan(p["below"]))]
    upper = all(p["upper"] > p["below"] for _, p in parts) if parts else None

    def listed(vals):
        return ", ".join(f"{fmt(v)} at μ = {mu:g}" for mu, v in vals) or "–"
    fails = [(mu, f, sl["below"]) for mu, f, p, sl in rows
             if f < PAPER_THRESHOLD and not math.isnan(p["below"]) and p["below"] >= SMALL_SLIDING]
    why = ("It fails at " + ", ".join(f"μ = {mu:g} (f = {fmt(f)} at the end, slipping fraction {fmt(sl)} "
                                          f"below its upper part)" for mu, f, sl in fails) +
           "; the stable columns nearest μ_c carry more sliding contacts, and the flag also counts stuck "
           "contacts left at the cap by the spring rule, which the slipping fraction does not "
           "(docs/analysis.md).") if fails else ""
    ups = ", ".join(f"{fmt(p['upper'])} against {fmt(p['below'])} at μ = {mu:g}" for mu, p in parts) or "–"
    return (f"The paper's reading of Fig. 12, checked on the at-cap flag (the paper's \"maximum reached\"). "
            f"The stable columns have a very small fraction of sliding contacts (below {SMALL_SLIDING:g} under "
            f"their upper part, the top {100 * (1 - TOP_PART):.0f}% of their height, which the paper names apart): "
            f"{verdict(small)} ({listed(stable)}).{(' ' + why) if why else ''} The fraction increases with "
            f"decreasing μ: {verdict(rises)} "
            f"({listed([(mu, p['all']) for mu, _, p, _ in rows])}). In the upper part of all columns many contacts "
            f"slide (more than below it): {verdict(upper)} ({ups}).")


def section_fig12(pts, fig, rel):
    lines = ["## Fig. 12: sliding contacts versus height at t = 1000 (ℓ = 40, a = 3)", ""]
    if not pts:
        return lines + ["Not available yet: drawn from the done Figs. 2, 3 and 11 points.", ""]
    pts = sorted(pts, key=lambda q: -q.mu)
    lines += ["| point | μ | frame | at-cap (sliding) fraction | below the upper part | upper part | "
              "slipping fraction | below the upper part | upper part | f(end) | paper |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    rows = []
    for pt in pts:
        fr = pt.frame(PAPER_T_INTERMEDIATE)
        c = pt.csv(fr[0], "sliding_z.csv") if fr else None
        nan3 = {"all": math.nan, "upper": math.nan, "below": math.nan}
        cap, slip = (sliding_parts(c, k) if c and k in c else nan3
                     for k in ("sliding_fraction", "slipping_fraction"))
        f_end = pt.stages.get("collapse", {}).get("f", math.nan)
        paper = "stable: a very small fraction" if f_end < PAPER_THRESHOLD else "collapsing: a large fraction"
        lines.append(f"| {pt.id} | {pt.mu:g} | {fr[0] if fr else '–'} | " +
                     " | ".join(fmt(d[k]) for d in (cap, slip) for k in ("all", "below", "upper")) +
                     f" | {fmt(f_end, 4)} | {paper} |")
        if c:
            rows.append((pt.mu, f_end, cap, slip))
    lines += ["", f"At-cap: |f_t| at μ|f_n| (today's flag); slipping: a slip above the analysis threshold over the "
              f"run's slip window (docs/analysis.md says which one the paper's Fig. 12 most likely counts). Both "
              f"contact-weighted from the frame's sliding_z.csv; the upper part is the contacts at z − z0 of at "
              f"least {TOP_PART:g} of the highest contact bin. The report counts a fraction below {SMALL_SLIDING} as "
              f"the paper's \"very small\".", ""]
    lines += [fig12_reading(rows), ""] if rows else []
    lines += fig.linked(rel, "fig12_sliding.py", pts, "fig12.png", "Fig. 12", "--time", f"{PAPER_T_INTERMEDIATE:g}")
    return lines


# ------------------------------------------------------------------------------------------------

MARK = "@@results@@/"  # where a link under results/paper/ starts; replaced per output file


def report(points, results, doc=None):
    """Writes results/report.md and, with doc (a path, normally docs/reproduction.md), that page;
    returns the report's lines."""
    results = os.path.abspath(results)
    fig = Figures(results)

    def rel(path):
        return MARK + os.path.relpath(path, results)
    try:
        t1, f23, f11 = (done(points, results, g) for g in ("table1", "fig23", "fig11"))
        lines = ["# The paper at its own size: *Collapse of columns of granular rods*", "",
                 "Generated by `scripts/paper_campaign.py report` (scripts/paper_report.py) from results/paper/ "
                 "alone; do not edit by hand. Each point's committed files are its summary.json, f(t) and the "
                 "tables of `rodpile analyze`; the figures are drawn from them by scripts/plots/. A point run by "
                 "more than one engine build is flagged (†): compare it with care, or rerun it (builds that "
                 "compute bitwise the same, declared with the evidence in results/paper/engines.json, count as "
                 "one and are joined by ≡). A point whose "
                 "definition (config file or overrides) has changed since it ran is flagged (‡): rerun it.", ""]
        status = section_status(points, results)
        n_done = sum(1 for p in points if (pc.read_json(os.path.join(results, p["id"], "summary.json")) or {})
                     .get("status") == "done")
        lines += [f"**{n_done} of {len(points)} points done.** " + status[-2] + " Every point, its state and "
                  "engine: [Campaign status](#campaign-status) at the end of this section. Run or continue the "
                  "campaign with `scripts/paper_campaign.py run --jobs 2 --hours H --park --commit`, regenerate "
                  "this page with `scripts/paper_campaign.py report --doc` (docs/campaign.md).", ""]
        lines += section_table1(t1, os.path.join(os.path.dirname(results), "jamming"),
                                os.path.join(os.path.dirname(results), "calibration", "baseline"))
        lines += section_fig23(f23, fig, rel, t1)
        lines += section_scan(points, results, rel)
        lines += section_settled(t1, fig, rel)
        lines += section_fig10(done(points, results, "fig10"), fig, rel)
        lines += section_fig11(f11, fig, rel, f23)
        lines += section_fig12(f23 + f11, fig, rel)
        lines += ["## Campaign status", ""] + status
        os.makedirs(results, exist_ok=True)
        text = "\n".join(lines)
        with open(os.path.join(results, "report.md"), "w") as fh:
            fh.write(text.replace(MARK, "") + "\n")
        if doc:
            doc = os.path.abspath(doc)
            write_doc(doc, text.replace(MARK, os.path.relpath(results, os.path.dirname(doc)) + "/").splitlines())
        fig.finish()
        return text.replace(MARK, "").splitlines()
    finally:
        fig.close()


def write_doc(path, lines):
    """docs/reproduction.md (path): the paper-size report, then the quick reduced-size one
    (docs/reproduction-reduced.md, its headings one level down outside code blocks)."""
    quick = os.path.join(pc.REPO, "docs", "reproduction-reduced.md")
    out = list(lines)
    if os.path.exists(quick):
        out += ["", "# Second section: the quick report at reduced size", "",
                "Copied from docs/reproduction-reduced.md (`bash scripts/reproduction.sh`: N = 400–1450 sweeps and "
                "four N = 6144 single runs, minutes to hours instead of the campaign's days).", ""]
        fence = False
        with open(quick) as fh:
            for ln in fh.read().splitlines():
                if ln.startswith("```"):
                    fence = not fence
                out.append("#" + ln if ln.startswith("#") and not fence else ln)
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        fh.write("\n".join(out) + "\n")
    os.replace(tmp, path)
