#!/usr/bin/python3
"""Reduced-size reproduction report: docs/reproduction-reduced.md and docs/img/reproduction/*.png from real runs.

Sources (any of them may be missing or unfinished; what is missing is reported as such):
  * a sweep directory (`rodpile sweep`, default runs/sweep-reduced): Table 1, Figs. 4 and 5, and the
    settled states at mu = --profile-mu (0.1, as in the paper) for Figs. 6, 7 and 9;
  * a directory of single runs with trajectory contact dumps (default runs/central): the runs of
    length --collapse-l (40) give Figs. 11 and 12, and those at mu = --profile-mu add rows to Table 1.

Everything the report says about our runs is computed here from the run files (summary.json,
sweep.json, collapse_nout.csv) and from `rodpile analyze` / `rodpile sweep --aggregate`, which this
script runs into --work (default runs/reproduction), never into the sources. Their outputs are
cached: a step is rerun only when its inputs (size and mtime of every input file, the command, the
executable) changed. The paper's numbers are the PAPER_* constants (below and in scripts/paper_numbers.py), each with the place in
the paper it comes from.

Run with Debian's /usr/bin/python3 (matplotlib, numpy): `bash scripts/reproduction.sh`.
"""
import argparse
import csv
import json
import math
import os
import shutil
import subprocess
import sys
import time
import tomllib

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# The CSV readers of the figure scripts (scripts/plots/plotlib.py).
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "plots"))
import figures  # noqa: E402  (the drawing of the paper's figures, shared with the figure scripts)
from plotlib import num, read_csv_rows  # noqa: E402
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from run_layer import stages  # noqa: E402  (summary.json by the code base's one rule)

# ------------------------------------------------------------------------------------------------
# The paper's numbers: C. Heussinger, "Collapse of columns of granular rods" (arXiv:2301.05596;
# shared/seed/collapse-of-columns-of-granular-rods.tex). Section names are those of the paper.

# Table 1 ("Gravity-settled state within container"): l, phi0, phi_f, compaction; mu = 0.1, a = 3
# (scripts/paper_numbers.py, shared with scripts/paper_report.py).
from paper_numbers import (PAPER_END_PER_ROD, PAPER_FIG11_MU, PAPER_L20_COLLAPSES_MU, PAPER_L20_STANDS_MU,  # noqa: E402
                           PAPER_L40_COLLAPSES_MU, PAPER_L40_STANDS_MU, PAPER_ORDER_L40,
                           PAPER_SIDE_TOP, PAPER_T_INTERMEDIATE, PAPER_T_LATE, PAPER_TABLE1, PAPER_THRESHOLD)
# "Particle-surface interactions": mu_W = 10, c_t = c_n = 2 at the floor; k_n = 1, k_t = 2 k_n / 7 and
# gamma = 0.01 for rods and floor alike.
PAPER_KT = 2.0 / 7.0
PAPER_GAMMA = 0.01
PAPER_MU_W = 10.0
PAPER_FLOOR_C = 2.0
# "Procedure": N = 6144 ... 18432, L_x = L_y > 3 l, L_z = a L_x with a = 1, 2, 3.
PAPER_N = (6144, 18432)
PAPER_LX_OVER_L = 3.0
# "Transition from collapse to free-standing": f(mu) and mu_c(l) (Figs. 4, 5) use a = 1 columns;
# "Gravity-settled state": Table 1 and Figs. 6-9 use a = 3; Figs. 2, 3, 11 show a = 3 columns.
PAPER_A_FIG45 = 1
PAPER_A_SETTLED = 3
# Fig. 4 caption: l = 0.1 ... 40; "Gravity-settled state": l = 10 ... 40, at l = 10, 20, 40.
PAPER_LENGTHS_SETTLED = (10, 20, 40)
# Text around Fig. 9: f_n and f_t/mu grow linearly with depth, f_t/mu somewhat smaller than f_n,
# f_{n,t} ~ l for l = 10, 20, 40; vertical pressure p_v = rho_m g (h_max - h), independent of l.
PAPER_FORCE_EXPONENT = 1.0

# The report's own choices (stated in the report).
TOP_BAND = (0.7, 0.9)     # h/h_max band called "near the top" for the side contacts of Fig. 7
BOTTOM_BAND = (0.1, 0.3)  # h/h_max band called "deep" (towards the floor, above the floor layer)
FLOOR_BAND = (0.0, 0.1)   # the floor layer, where floor contacts take the place of side contacts
FIT_BAND = (0.1, 0.9)     # h/h_max range of the force and pressure fits of Fig. 9
SMALL_SLIDING = 0.2      # f_sl below this counts as the paper's "very small fraction" (Fig. 12)
LATE_FRACTION = 0.2       # "late" part of a collapse, for the check that f has stopped rising
SIDE_TOL = 0.5            # tolerance on the paper's 7-7.5 side contacts near the top
DPI = 100

# ------------------------------------------------------------------------------------------------
# Small helpers


def read_json(path):
    with open(path) as f:
        return json.load(f)


def read_csv(path):
    """Columns of a CSV file as name -> numpy array (non-numbers become nan)."""
    with open(path, newline="") as f:
        rd = csv.DictReader(f)
        rows = list(rd)
        names = rd.fieldnames or []
    out = {}
    for n in names:
        vals = []
        for r in rows:
            try:
                vals.append(float(r[n]))
            except (TypeError, ValueError):
                vals.append(math.nan)
        out[n] = np.array(vals, dtype=float)
    return out


def isnum(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def fmt(x, nd=3):
    """A number for the report, or '–' when unknown."""
    if x is None or not isnum(x):
        return "–"
    return f"{x:.{nd}f}"


def fmt_d(x, nd=2):
    """A length in d, or '–'."""
    return f"{x:.{nd}f} d" if x is not None and isnum(x) else "–"


def verdict(flags, yes, no, unknown="cannot be decided (a value is missing)."):
    """' — yes' when every flag is True, ' — no' when one is False, else unknown (None flags)."""
    if any(f is None for f in flags) or not flags:
        return " — " + unknown
    return " — " + (yes if all(flags) else no)


def less(a, b):
    return (a < b) if isnum(a) and isnum(b) else None


def fmt_g(x, nd=3):
    if x is None or not isnum(x):
        return "–"
    return f"{x:.{nd}g}"


def pct(x, nd=1):
    if x is None or not isnum(x):
        return "–"
    return f"{100 * x:.{nd}f}%"


def lstr(x):
    """Compact l or mu value: 0.1, 10, 40."""
    return f"{x:g}"


def hms(s):
    if not isnum(s):
        return "–"
    if s < 0.1:
        return "< 0.1 s"
    if s < 10:
        return f"{s:.1f} s"
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.2f} h"


def mean_sem(vals):
    v = [x for x in vals if isnum(x)]
    if not v:
        return math.nan, math.nan, 0
    m = sum(v) / len(v)
    if len(v) < 2:
        return m, math.nan, len(v)
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1))
    return m, sd / math.sqrt(len(v)), len(v)


def pm(m, s, nd=3, percent=False):
    f = pct if percent else (lambda x: fmt(x, nd))
    if not isnum(m):
        return "–"
    return f(m) + (f" ± {f(s)}" if isnum(s) else "")


def same(a, b):
    return isnum(a) and isnum(b) and abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))


def yes_no(flag):
    return "yes" if flag else "no"


class Ctx:
    """Paths and options of one report."""

    def __init__(self, a):
        self.root = os.path.abspath(a.root)
        self.sweep = os.path.abspath(a.sweep)
        self.central = os.path.abspath(a.central)
        self.work = os.path.abspath(a.work)
        self.out = os.path.abspath(a.out)
        self.img = os.path.abspath(a.img)
        self.exe = os.path.abspath(a.rodpile)
        self.profile_mu = a.profile_mu
        self.collapse_l = a.collapse_l
        self.threads = a.threads
        self.log = []  # commands run or reused: (display command, wall_s, cached)

    def rel(self, p):
        """A path as shown in the report: relative to the repository root when inside it."""
        p = os.path.abspath(p)
        r = os.path.relpath(p, self.root)
        return p if r.startswith("..") else r

    def img_link(self, name):
        return os.path.relpath(os.path.join(self.img, name), os.path.dirname(self.out))


def file_key(paths, ctx):
    """Size and mtime of every input file (symlinks followed)."""
    out = []
    for p in sorted(set(paths)):
        try:
            st = os.stat(p)
            out.append([ctx.rel(p), st.st_size, st.st_mtime_ns])
        except OSError:
            out.append([ctx.rel(p), None, None])
    return out


def cached_step(ctx, out_dir, inputs, cmd, stamp_dir=None):
    """Run `cmd` (a list; cwd = repository root) writing into out_dir unless the stamp in
    stamp_dir (default out_dir) says the same command already ran on the same inputs.
    Returns dict(wall_s, cached, ok, log)."""
    stamp_dir = stamp_dir or out_dir
    stamp = os.path.join(stamp_dir, "reproduction-stamp.json")
    disp = " ".join(ctx.rel(c) if os.path.isabs(c) else c for c in cmd)
    key = {"cmd": disp, "inputs": file_key(inputs, ctx), "exe": file_key([ctx.exe], ctx)}
    if os.path.isfile(stamp):
        try:
            old = read_json(stamp)
            if old.get("key") == key and old.get("ok"):
                ctx.log.append((disp, old.get("wall_s"), True))
                return dict(wall_s=old.get("wall_s"), cached=True, ok=True, log=old.get("log", ""))
        except (OSError, ValueError):
            pass
    if stamp_dir == out_dir and os.path.isdir(out_dir):
        shutil.rmtree(out_dir)
    os.makedirs(stamp_dir, exist_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS=str(ctx.threads))
    t0 = time.monotonic()
    p = subprocess.run(cmd, cwd=ctx.root, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.monotonic() - t0
    ok = p.returncode == 0
    log = p.stdout[-4000:]
    os.makedirs(stamp_dir, exist_ok=True)
    with open(stamp, "w") as f:
        json.dump({"key": key, "ok": ok, "wall_s": wall, "log": log}, f, indent=1)
    ctx.log.append((disp, wall, False))
    if not ok:
        print(f"reproduction: command failed ({p.returncode}): {disp}\n{log}", file=sys.stderr)
    return dict(wall_s=wall, cached=False, ok=ok, log=log)


def symlink(target, link):
    """Make `link` a symlink to `target` (absolute), replacing what is there."""
    target = os.path.abspath(target)
    if os.path.islink(link) and os.readlink(link) == target:
        return
    if os.path.lexists(link):
        if os.path.isdir(link) and not os.path.islink(link):
            shutil.rmtree(link)
        else:
            os.remove(link)
    os.symlink(target, link)


def dump_step(path):
    """TIMESTEP of a LAMMPS-style dump (first frame)."""
    with open(path) as f:
        for _ in range(20):
            line = f.readline()
            if not line:
                break
            if line.startswith("ITEM: TIMESTEP"):
                return int(f.readline().split()[0])
    return None


# ------------------------------------------------------------------------------------------------
# Runs


class Run:
    """One `rodpile run` directory: its parameters and results from summary.json."""

    def __init__(self, d, manifest_point=None):
        self.dir = d
        self.id = os.path.basename(os.path.normpath(d))
        self.mp = manifest_point or {}
        p = os.path.join(d, "summary.json")
        self.summary = read_json(p) if os.path.isfile(p) else None
        s = self.summary or {}
        self.stages = stages(s)  # the last finished entry of each name
        cfg = s.get("config", {})
        # The config in effect: config.toml (a resumed run may have an edited one), else summary.json's.
        ct = os.path.join(d, "config.toml")
        if os.path.isfile(ct):
            try:
                with open(ct, "rb") as f:
                    now = tomllib.load(f)
                cfg = dict(cfg, **{k: v for k, v in now.items() if isinstance(v, dict)})
            except (OSError, ValueError):
                pass
        sysc, der = cfg.get("system", {}), s.get("config", {}).get("derived", {})
        params = self.mp.get("params", {})
        self.l = sysc.get("length", params.get("system.length", math.nan))
        self.mu = cfg.get("contact", {}).get("mu", params.get("contact.mu", math.nan))
        self.seed = cfg.get("run", {}).get("seed", params.get("run.seed"))
        self.N = s.get("N", sysc.get("rods", params.get("system.rods")))
        self.phi0 = sysc.get("phi0", params.get("system.phi0", math.nan))
        self.aspect = sysc.get("aspect", math.nan)
        self.lx = der.get("lx", sysc.get("lx", math.nan))
        self.lz = der.get("lz", math.nan)
        self.t_settle = cfg.get("settle", {}).get("t_max", math.nan)
        self.t_collapse = cfg.get("collapse", {}).get("t_max", math.nan)
        self.until_rest = cfg.get("collapse", {}).get("until_rest")
        self.dt = cfg.get("integration", {}).get("dt", math.nan)
        self.g = cfg.get("gravity", {}).get("g", math.nan)
        self.status = s.get("status", self.mp.get("status", "pending") if self.mp else "pending")
        self.done = s.get("status") == "done"
        st = self.stages.get("settle", {})
        self.settle_done = st.get("status") == "done"
        self.wall_total = sum(x.get("wall_s", 0.0) for x in s.get("stages", [])) if s else math.nan
        self.wall_manifest = self.mp.get("wall_s", math.nan)

    def stage(self, name, key, default=math.nan):
        return self.stages.get(name, {}).get(key, default)

    def collapse_duration(self):
        c, s = self.stage("collapse", "end_time"), self.stage("settle", "end_time")
        return c - s if isnum(c) and isnum(s) else math.nan


def late_rise(run):
    """Rise of f over the last LATE_FRACTION of the collapse (collapse_nout.csv), nan if unknown."""
    p = os.path.join(run.dir, "collapse_nout.csv")
    if not os.path.isfile(p):
        return math.nan
    c = read_csv(p)
    t, f = c.get("stage_time"), c.get("f")
    if t is None or f is None or len(t) < 2:
        return math.nan
    return float(f[-1] - np.interp(t[-1] * (1.0 - LATE_FRACTION), t, f))


def load_sweep(ctx):
    """The sweep's runs (from the manifest, else runs/*), or None when there is no sweep."""
    man_path = os.path.join(ctx.sweep, "sweep.json")
    runs_dir = os.path.join(ctx.sweep, "runs")
    manifest = read_json(man_path) if os.path.isfile(man_path) else None
    runs = []
    if manifest:
        for p in manifest.get("points", []):
            runs.append(Run(os.path.join(ctx.sweep, p.get("dir", "runs/" + p.get("id", ""))), p))
    elif os.path.isdir(runs_dir):
        for name in sorted(os.listdir(runs_dir)):
            d = os.path.join(runs_dir, name)
            if os.path.isdir(d):
                runs.append(Run(d))
    if not runs:
        return None
    return dict(manifest=manifest, runs=runs)


def load_central(ctx):
    if not os.path.isdir(ctx.central):
        return []
    out = []
    for name in sorted(os.listdir(ctx.central)):
        d = os.path.join(ctx.central, name)
        if os.path.isdir(d) and os.path.isfile(os.path.join(d, "summary.json")):
            out.append(Run(d))
    return out


def sweep_elapsed(sweep):
    """Elapsed time of the sweep from file times: the earliest config.input.toml (written when
    the sweep set up its points) to the latest summary.json of a finished point."""
    starts, ends = [], []
    for r in sweep["runs"]:
        ci = os.path.join(r.dir, "config.input.toml")
        if os.path.isfile(ci):
            starts.append(os.stat(ci).st_mtime)
        if r.done:
            ends.append(os.stat(os.path.join(r.dir, "summary.json")).st_mtime)
    if not starts or not ends:
        return math.nan
    return max(ends) - min(starts)


# ------------------------------------------------------------------------------------------------
# Analysis steps (cached)


def aggregate(ctx, sweep):
    """`rodpile sweep --aggregate` on a shadow of the sweep directory (a copy of the manifest and
    a link to its runs/), so that the sweep directory itself is not written to."""
    shadow = os.path.join(ctx.work, "sweep-aggregate")
    os.makedirs(shadow, exist_ok=True)
    symlink(os.path.join(ctx.sweep, "runs"), os.path.join(shadow, "runs"))
    man = os.path.join(ctx.sweep, "sweep.json")
    inputs = [os.path.join(r.dir, "summary.json") for r in sweep["runs"] if r.summary is not None]
    if os.path.isfile(man):
        inputs.append(man)
        # The manifest's 'updated' and running states change while the sweep runs; the result
        # depends on the summaries, so copy it every time but key on the summaries only.
        shutil.copyfile(man, os.path.join(shadow, "sweep.json"))
        inputs.remove(man)
    res = cached_step(ctx, os.path.join(shadow, "aggregate"), inputs,
                      [ctx.exe, "sweep", "--aggregate", shadow, "--no-plots"], stamp_dir=shadow)
    agg = os.path.join(shadow, "aggregate")
    out = dict(dir=agg, ok=res["ok"])
    for name in ("f_vs_mu", "mu_c", "runs"):
        p = os.path.join(agg, name + ".csv")
        out[name] = read_csv_rows(p) if os.path.isfile(p) else []
    return out


def settled_shadow(ctx, run):
    """A run directory for `rodpile analyze` that holds only the settled state, with the runner's
    settle.contacts.dump (tangential springs included) as the contact dump of that step: analyze
    takes contacts from traj/contacts.<step>.dump and would otherwise recompute them with zero
    tangential springs (f_t = 0)."""
    sd = os.path.join(run.dir, "settle.dump")
    cd = os.path.join(run.dir, "settle.contacts.dump")
    if not (os.path.isfile(sd) and os.path.isfile(cd)):
        return None, []
    step = dump_step(sd)
    if step is None or dump_step(cd) != step:
        return None, []
    sh = os.path.join(ctx.work, "shadow", run.id)
    os.makedirs(os.path.join(sh, "traj"), exist_ok=True)
    for name in ("summary.json", "config.toml", "settle.dump"):
        if os.path.isfile(os.path.join(run.dir, name)):
            symlink(os.path.join(run.dir, name), os.path.join(sh, name))
    # only the settled frame in traj/
    want = {f"frame.{step:012d}.dump", f"contacts.{step:012d}.dump"}
    for name in os.listdir(os.path.join(sh, "traj")):
        if name not in want:
            os.remove(os.path.join(sh, "traj", name))
    symlink(sd, os.path.join(sh, "traj", f"frame.{step:012d}.dump"))
    symlink(cd, os.path.join(sh, "traj", f"contacts.{step:012d}.dump"))
    return sh, [sd, cd, os.path.join(run.dir, "config.toml")]


def profiles(ctx, sweep):
    """Pooled settled states at mu = profile_mu, one per l: dict l -> info."""
    out = {}
    if not sweep:
        return out
    by_l = {}
    for r in sweep["runs"]:
        if isnum(r.l) and same(r.mu, ctx.profile_mu):
            by_l.setdefault(r.l, []).append(r)
    for l, runs in sorted(by_l.items()):
        ready = [r for r in runs if r.settle_done]
        info = dict(l=l, runs=runs, used=[], dir=None)
        shadows, inputs = [], []
        for r in ready:
            sh, inp = settled_shadow(ctx, r)
            if sh:
                shadows.append(sh)
                inputs += inp
                info["used"].append(r)
        if shadows:
            od = os.path.join(ctx.work, "profiles", f"l{lstr(l)}_mu{lstr(ctx.profile_mu)}")
            res = cached_step(ctx, od, inputs,
                              [ctx.exe, "analyze", "--average", *shadows, "--out", od, "--no-plots",
                               "--no-render", "--no-movie", "--threads", str(ctx.threads), "--progress", "off"])
            if res["ok"] and os.path.isfile(os.path.join(od, "settled", "summary.json")):
                info["dir"] = od
                info["wall_s"] = res["wall_s"]
                info["meta"] = read_json(os.path.join(od, "meta.json"))
        out[l] = info
    return out


def analyze_central(ctx, run):
    """`rodpile analyze RUN_DIR --out work/central/<id>` (every trajectory frame)."""
    od = os.path.join(ctx.work, "central", run.id)
    inputs = [os.path.join(run.dir, n) for n in ("summary.json", "config.toml", "settle.dump", "final.dump")
              if os.path.isfile(os.path.join(run.dir, n))]
    traj = os.path.join(run.dir, "traj")
    if os.path.isdir(traj):
        inputs += [os.path.join(traj, n) for n in os.listdir(traj)]
    res = cached_step(ctx, od, inputs,
                      [ctx.exe, "analyze", run.dir, "--out", od, "--no-plots", "--no-render", "--no-movie",
                       "--threads", str(ctx.threads), "--progress", "off"])
    if not res["ok"]:
        return None
    return dict(dir=od, wall_s=res["wall_s"], meta=read_json(os.path.join(od, "meta.json")))


def frame_dirs(adir):
    """(time, dir) of the analysed frames of an analysis directory."""
    out = []
    for name in sorted(os.listdir(adir)):
        p = os.path.join(adir, name, "summary.json")
        if os.path.isfile(p):
            out.append((read_json(p).get("time", math.nan), os.path.join(adir, name)))
    return out


def nearest_frame(adir, t):
    fr = [x for x in frame_dirs(adir) if isnum(x[0]) and os.path.basename(x[1]) != "final"]
    if not fr:
        return None
    return min(fr, key=lambda x: abs(x[0] - t))


def scalars(fdir):
    return read_json(os.path.join(fdir, "summary.json")).get("scalars", {})


# ------------------------------------------------------------------------------------------------
# Figures


def legend(ax, **kw):
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def save(fig, ctx, name):
    os.makedirs(ctx.img, exist_ok=True)
    fig.tight_layout()
    p = os.path.join(ctx.img, name)
    fig.savefig(p, dpi=DPI)
    plt.close(fig)
    return name


def colors_for(values):
    vals = sorted(set(values))
    cmap = plt.get_cmap("viridis")
    return {v: cmap(0.1 + 0.75 * k / max(1, len(vals) - 1)) for k, v in enumerate(vals)}


def band_mean(x, y, w, band):
    """Weighted mean of y over bins with band[0] <= x < band[1] (weights w, nan skipped)."""
    m = (x >= band[0]) & (x < band[1]) & np.isfinite(y) & np.isfinite(w) & (w > 0)
    if not m.any():
        return math.nan
    return float(np.sum(y[m] * w[m]) / np.sum(w[m]))


def r_squared(x, y):
    m = np.isfinite(x) & np.isfinite(y)
    if m.sum() < 3:
        return math.nan
    c = np.corrcoef(x[m], y[m])[0, 1]
    return float(c * c)


def fit_slope(x, y, through_origin=False):
    m = np.isfinite(x) & np.isfinite(y)
    if m.sum() < 2:
        return math.nan, math.nan
    x, y = x[m], y[m]
    if through_origin:
        return float(np.sum(x * y) / np.sum(x * x)), 0.0
    a, b = np.polyfit(x, y, 1)
    return float(a), float(b)


# ------------------------------------------------------------------------------------------------
# Sections. Each returns markdown lines.


def section_status(ctx, sweep, central, prof):
    L = ["## Data and its state", ""]
    L += ["| source | runs | finished | what it gives |", "|---|---|---|---|"]
    if sweep:
        n = len(sweep["runs"])
        nd = sum(r.done for r in sweep["runs"])
        by_l = {}
        for r in sweep["runs"]:
            by_l.setdefault(r.l, [0, 0])
            by_l[r.l][0] += 1
            by_l[r.l][1] += r.done
        per = ", ".join(f"ℓ = {lstr(l)}: {d}/{t}" for l, (t, d) in sorted(by_l.items()))
        L.append(f"| sweep `{ctx.rel(ctx.sweep)}` | {n} | {nd} ({per}) | Table 1, Figs. 4, 5; settled states at "
                 f"μ = {lstr(ctx.profile_mu)} for Figs. 6, 7, 9 |")
    else:
        L.append(f"| sweep `{ctx.rel(ctx.sweep)}` | – | not available yet | Table 1, Figs. 4, 5, 6, 7, 9 |")
    if central:
        nd = sum(r.done for r in central)
        names = ", ".join(f"`{r.id}`" + ("" if r.done else " (unfinished)") for r in central)
        L.append(f"| single runs `{ctx.rel(ctx.central)}` | {len(central)} | {nd} ({names}) | Figs. 11, 12 "
                 f"(ℓ = {lstr(ctx.collapse_l)}); Table 1 rows at μ = {lstr(ctx.profile_mu)} |")
    else:
        L.append(f"| single runs `{ctx.rel(ctx.central)}` | – | not available yet | Figs. 11, 12 |")
    L.append("")
    if sweep and not all(r.done for r in sweep["runs"]):
        L += ["The sweep is **not finished**: every number below uses the runs that were done when this report "
              "was written, and each section names what is still missing.", ""]
    return L


def section_sizes(ctx, sweep, central):
    L = ["## Sizes used", ""]
    L += ["| source | ℓ | N | φ0 | a = L_z/L_x | L_x [d] | L_x/ℓ | μ | seeds | settle t_max | collapse t_max | dt | g |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def row(src, runs):
        r0 = runs[0]
        mus = ", ".join(lstr(m) for m in sorted({r.mu for r in runs if isnum(r.mu)}))
        seeds = ", ".join(str(s) for s in sorted({r.seed for r in runs if r.seed is not None}))
        a = r0.aspect
        lxl = r0.lx / r0.l if isnum(r0.lx) and isnum(r0.l) and r0.l > 0 else math.nan
        t_col = fmt_g(r0.t_collapse, 5) + (" (or at rest)" if r0.until_rest else "")
        return (f"| {src} | {lstr(r0.l)} | {r0.N} | {fmt_g(r0.phi0)} | {fmt_g(a)} | {fmt(r0.lx, 1)} | "
                f"{fmt(lxl, 2) if r0.l >= 1 else '–'} | {mus} | {seeds} | {fmt_g(r0.t_settle, 5)} | {t_col} | "
                f"{fmt_g(r0.dt)} | {fmt_g(r0.g)} |")

    any_row = False
    if sweep:
        by_l = {}
        for r in sweep["runs"]:
            if r.summary is not None:
                by_l.setdefault((r.l, r.N, r.phi0), []).append(r)
        for k in sorted(by_l):
            L.append(row("sweep", by_l[k]))
            any_row = True
    for r in central:
        L.append(row(f"`{r.id}`", [r]))
        any_row = True
    if not any_row:
        L.append("| – | no run has a summary.json yet | | | | | | | | | | | |")
    L += ["", f"The paper: N = {PAPER_N[0]} … {PAPER_N[1]}, L_x = L_y > {PAPER_LX_OVER_L:g} ℓ, a = "
          f"{PAPER_A_FIG45} for Figs. 4–5 and a = {PAPER_A_SETTLED} for Table 1 and Figs. 6–12, collapse "
          f"followed to t = {PAPER_T_LATE:g} (Fig. 11). Units: d = 1, k_n = 1, m = 1, τ = √(m/k_n) "
          "(docs/model.md).", ""]
    return L


def section_commands(ctx, sweep):
    L = ["## Commands", ""]
    L.append("```sh")
    if sweep and sweep.get("manifest"):
        sf = sweep["manifest"].get("sweep_file", "")
        L.append(f"rodpile sweep {ctx.rel(sf) if sf else 'SWEEP.toml'}        # the sweep "
                 f"(jobs {sweep['manifest'].get('execution', {}).get('jobs', '?')}, "
                 f"threads {sweep['manifest'].get('execution', {}).get('threads_per_job', '?')} each)")
    central = ctx.rel(ctx.central)
    paper = os.path.basename(os.path.normpath(ctx.central)) == "paper_a1"
    L.append(f"bash scripts/central_result.sh{' --paper' if paper else ''}                 # the single runs ({central})")
    extra = "" if central == "runs/central" else f" --central {central}"
    L.append(f"bash scripts/reproduction.sh{extra}    # this report (runs the commands below)")
    L.append("```")
    L += ["", "The report script ran (or reused from an earlier invocation, when their inputs were unchanged):", "",
          "```sh"]
    seen = set()
    for disp, wall, cached in ctx.log:
        if disp in seen:
            continue
        seen.add(disp)
        L.append(disp)
    L += ["```", "", f"Executable: `{ctx.rel(ctx.exe)}` ({version(ctx)}).", ""]
    return L


def version(ctx):
    try:
        return subprocess.run([ctx.exe, "--version"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, timeout=30).stdout.strip().splitlines()[0]
    except (OSError, subprocess.SubprocessError, IndexError):
        return "version unknown"


def section_walltimes(ctx, sweep, central, prof, cen_an):
    L = ["## Wall times", ""]
    if sweep:
        man = sweep.get("manifest") or {}
        ex = man.get("execution", {})
        L += ["| sweep ℓ | finished runs | wall time per run: mean (min – max) | settle | collapse | sum over runs |",
              "|---|---|---|---|---|---|"]
        by_l = {}
        for r in sweep["runs"]:
            if r.done:
                by_l.setdefault(r.l, []).append(r)
        total = 0.0
        for l, rs in sorted(by_l.items()):
            w = [r.wall_manifest if isnum(r.wall_manifest) and r.wall_manifest > 0 else r.wall_total for r in rs]
            total += sum(w)
            ws = [r.stage("settle", "wall_s") for r in rs]
            wc = [r.stage("collapse", "wall_s") for r in rs]
            L.append(f"| {lstr(l)} | {len(rs)} | {hms(np.mean(w))} ({hms(min(w))} – {hms(max(w))}) | "
                     f"{hms(np.mean(ws))} | {hms(np.mean(wc))} | {hms(sum(w))} |")
        if not by_l:
            L.append("| – | 0 | not available yet | | | |")
        el = sweep_elapsed(sweep)
        L += ["", f"Per-run times are the manifest's `wall_s` (sweep.json), the stage times summary.json's. "
              f"The sweep ran {ex.get('jobs', '?')} runs at a time with {ex.get('threads_per_job', '?')} thread(s) "
              f"each. Sum over finished runs: {hms(total)}; elapsed from the first point's config.input.toml to "
              f"the last finished summary.json (file times; the manifest records no start time): {hms(el)}."]
        L.append("")
    if central:
        L += ["| single run | N | prepare | settle | collapse | total |", "|---|---|---|---|---|---|"]
        for r in central:
            L.append(f"| `{r.id}` | {r.N} | {hms(r.stage('prepare', 'wall_s'))} | {hms(r.stage('settle', 'wall_s'))} | "
                     f"{hms(r.stage('collapse', 'wall_s'))} | {hms(r.wall_total)} |")
        L.append("")
    an = [(f"settled states ℓ = {lstr(l)}", p.get("wall_s")) for l, p in sorted(prof.items()) if p.get("dir")]
    an += [(f"`{k}`", v.get("wall_s")) for k, v in sorted(cen_an.items()) if v]
    if an:
        L.append("Analysis (`rodpile analyze`, one thread): " +
                 "; ".join(f"{n}: {hms(w)}" for n, w in an) + ".")
        L.append("")
    L += ["Stage times are summary.json's `wall_s`; a stage resumed from a checkpoint may count only the time after "
          "the resume. All runs shared a 2-core development machine with other jobs: the times say little about "
          "speed (docs/performance.md).", ""]
    return L


def section_table1(ctx, sweep, central):
    L = [f"## Table 1: compaction during settling (μ = {lstr(ctx.profile_mu)})", ""]
    L += ["The paper (Table 1, a = 3, μ = 0.1):", "",
          "| ℓ | φ0 | φ_f | compaction |", "|---|---|---|---|"]
    for l, p0, pf, c in PAPER_TABLE1:
        L.append(f"| {l} | {p0:g} | {pf:g} | {100 * c:.3g}% |")
    L += ["", "Here, from each run's summary.json (settle stage): φ_f = N v_p/(L_x L_y h_max) as in the paper "
          "(h_max = centre of the topmost rod above the floor), and the bulk φ of the slab "
          "0.25 h_max ≤ h < 0.75 h_max, which the free top surface of a small column does not bias:", "",
          "| source | ℓ | φ0 | runs | φ_f | compaction | bulk φ | bulk compaction | at rest (strict) | "
          "floor force / weight |", "|---|---|---|---|---|---|---|---|---|---|"]
    groups = []
    if sweep:
        by = {}
        for r in sweep["runs"]:
            if same(r.mu, ctx.profile_mu) and r.settle_done:
                by.setdefault((r.l, r.phi0), []).append(r)
        for k in sorted(by):
            groups.append(("sweep", k[0], k[1], by[k]))
    for r in central:
        if same(r.mu, ctx.profile_mu) and r.settle_done:
            groups.append((f"`{r.id}`", r.l, r.phi0, [r]))
    ours, singles = {}, []
    for src, l, p0, rs in groups:
        pf = mean_sem([r.stage("settle", "phi_settled") for r in rs])
        c = mean_sem([r.stage("settle", "compaction") for r in rs])
        pb = mean_sem([r.stage("settle", "phi_bulk") for r in rs])
        cb = mean_sem([r.stage("settle", "compaction_bulk") for r in rs])
        rest = sum(bool(r.stage("settle", "at_rest", False)) for r in rs)
        ffw = mean_sem([r.stage("settle", "floor_force_over_weight") for r in rs])
        L.append(f"| {src} | {lstr(l)} | {fmt_g(p0)} | {len(rs)} | {pm(pf[0], pf[1])} | {pm(c[0], c[1], percent=True)} | "
                 f"{pm(pb[0], pb[1])} | {pm(cb[0], cb[1], percent=True)} | {rest}/{len(rs)} | {fmt(ffw[0], 4)} |")
        if src == "sweep":
            ours[l] = dict(c=c[0], cb=cb[0], p0=p0)
        else:
            singles.append(dict(src=src, l=l, c=c[0], cb=cb[0], p0=p0))
    if not groups:
        L.append(f"| – | – | – | 0 | not available yet (no settled run at μ = {lstr(ctx.profile_mu)}) | | | | | |")
    L.append("")
    # Reading
    L.append("Reading:")
    L.append("")
    paper_by_l = {}
    for l, p0, pf, c in PAPER_TABLE1:
        paper_by_l.setdefault(l, []).append((p0, c))
    cmp_rows = [dict(src="sweep", l=l, **v) for l, v in sorted(ours.items())] + singles
    for o in cmp_rows:
        l = o["l"]
        if l not in paper_by_l:
            continue
        p0s = [p for p, _ in paper_by_l[l]]
        near = min(paper_by_l[l], key=lambda pc: abs(pc[0] - o["p0"]))
        src = "the sweep" if o["src"] == "sweep" else o["src"]
        L.append(f"* ℓ = {lstr(l)} ({src}): compaction {pct(o['c'])} (bulk {pct(o['cb'])}) from φ0 = "
                 f"{fmt_g(o['p0'])}; the paper has φ0 = {', '.join(f'{p:g}' for p in p0s)} for this ℓ, "
                 f"and {pct(near[1], 1)} at its " + ("same" if same(near[0], o["p0"]) else "nearest") +
                 f" φ0 = {near[0]:g}" + (" — ours is smaller." if isnum(o["c"]) and o["c"] < near[1] else
                                          " — ours is not smaller.") )
    rods = [l for l in sorted(ours) if l >= 1 and isnum(ours[l]["c"])]
    trend = (f"* The paper: compaction rises with ℓ ({pct(PAPER_TABLE1[0][3])} at ℓ = 10 → "
             f"{pct(PAPER_TABLE1[-1][3], 0)} at ℓ = 40). ")
    if len(rods) >= 2:
        cs = [ours[l]["c"] for l in rods]
        cbs = [ours[l]["cb"] for l in rods]
        mono = all(b > a for a, b in zip(cs, cs[1:]))
        mono_b = all(isnum(a) and isnum(b) and b > a for a, b in zip(cbs, cbs[1:]))
        L.append(trend + f"Here (sweep, ℓ = {', '.join(lstr(l) for l in rods)}): {', '.join(pct(c) for c in cs)} "
                 f"(bulk {', '.join(pct(c) for c in cbs)}) — " + ("rising with ℓ" if mono else "not rising with ℓ")
                 + (", in the bulk too." if mono_b else ", not in the bulk." if mono else
                    (", though rising in the bulk." if mono_b else ", nor in the bulk.")))
    else:
        L.append(trend + "Here: needs two rod lengths of the sweep; available: "
                 + (", ".join(f"ℓ = {lstr(l)}" for l in rods) or "none") + ".")
    sph = [l for l in sorted(ours) if l < 1 and isnum(ours[l]["c"])]
    for l in sph:
        L.append(f"* Near-spheres ℓ = {lstr(l)} (not in the paper's table): compaction {pct(ours[l]['c'])} from "
                 f"φ0 = {fmt_g(ours[l]['p0'])}.")
    if sweep and all(len({r.phi0 for r in sweep["runs"] if same(r.l, l)}) == 1 for l in ours):
        L.append("* The paper: for a given ℓ, the smaller φ0, the larger the compaction. Not checked here: the sweep has "
                 "one φ0 per ℓ.")
    if 20 not in ours:
        L.append("* ℓ = 20 was not run here (the paper's middle rows).")
    if sweep:
        for l in sorted({r.l for r in sweep["runs"] if same(r.mu, ctx.profile_mu) and not r.settle_done}):
            L.append(f"* ℓ = {lstr(l)}: settling at μ = {lstr(ctx.profile_mu)} not finished — not available yet.")
    L.append("")
    return L


def section_fig4(ctx, sweep, agg):
    L = ["## Fig. 4: fraction f = N_out/N that leaves the box, versus μ", ""]
    if not sweep or not agg or not agg["f_vs_mu"]:
        return L + ["Not available yet: no sweep run has finished its collapse.", ""]
    rows = agg["f_vs_mu"]
    ls = sorted({num(r["l"]) for r in rows})
    col = colors_for(ls)
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    ax = axs[0]
    by_l = {l: [(num(r["mu"]), num(r["f_mean"]), num(r["f_sem"])) for r in rows if num(r["l"]) == l] for l in ls}
    singles = {l: [(r.mu, r.stage("collapse", "f")) for r in sweep["runs"] if r.done and same(r.l, l)] for l in ls}
    figures.f_vs_mu(ax, by_l, PAPER_THRESHOLD, colors=col, singles=singles)
    ax.text(min(num(r["mu"]) for r in rows), PAPER_THRESHOLD + 0.01,
            f"threshold {PAPER_THRESHOLD:g}", fontsize=8)
    ax.set_ylim(0, max(0.8, max(num(r["f_mean"]) for r in rows) + 0.05))
    legend(ax, fontsize=8)
    ax.set_title("mean over seeds ± sem (crosses: single runs)", fontsize=9)
    # f(t) of the longest rods
    ax = axs[1]
    lmax = max(ls)
    runs = [r for r in sweep["runs"] if r.done and same(r.l, lmax)]
    mus = sorted({r.mu for r in runs})
    cm = colors_for(mus)
    seen = set()
    curves = []
    for r in sorted(runs, key=lambda r: (r.mu, r.seed or 0)):
        p = os.path.join(r.dir, "collapse_nout.csv")
        if not os.path.isfile(p):
            continue
        c = read_csv(p)
        curves.append((c["stage_time"], c["f"], f"μ = {lstr(r.mu)}" if r.mu not in seen else None, cm[r.mu]))
        seen.add(r.mu)
    figures.f_of_t(ax, curves, PAPER_THRESHOLD)
    ax.set_title(f"f(t) after the walls go, ℓ = {lstr(lmax)} (each seed)", fontsize=9)
    if seen:
        legend(ax, fontsize=8)
    fig.suptitle("Fig. 4 (paper): f versus μ for several ℓ — reduced sweep", fontsize=11)
    name = save(fig, ctx, "fig4_f_vs_mu.png")
    L += [f"![Fig. 4]({ctx.img_link(name)})", ""]
    L += ["| ℓ | " + " | ".join(f"μ = {lstr(m)}" for m in sorted({num(r['mu']) for r in rows})) + " |",
          "|---|" + "---|" * len({num(r['mu']) for r in rows})]
    mus_all = sorted({num(r["mu"]) for r in rows})
    for l in ls:
        cells = []
        for m in mus_all:
            rr = [r for r in rows if num(r["l"]) == l and num(r["mu"]) == m]
            cells.append(f"{pm(num(rr[0]['f_mean']), num(rr[0]['f_sem']))} (n={rr[0]['n_runs']})" if rr else "–")
        L.append(f"| {lstr(l)} | " + " | ".join(cells) + " |")
    L += ["", "f is the final value of each run (mean ± sem over seeds, from the aggregate's f_vs_mu.csv).", ""]
    L += ["The paper says, and what we find:", ""]

    def fl(l):
        return {num(r["mu"]): num(r["f_mean"]) for r in rows if num(r["l"]) == l}

    if 0.1 in [round(x, 6) for x in ls]:
        f01 = fl([x for x in ls if round(x, 6) == 0.1][0])
        allc = all(v >= PAPER_THRESHOLD for v in f01.values())
        L.append(f"* Near-spheres (ℓ = 0.1) collapse at every μ (f > {PAPER_THRESHOLD:g}): here f = "
                 f"{fmt(min(f01.values()), 2)} … {fmt(max(f01.values()), 2)} over μ = {lstr(min(f01))} … "
                 f"{lstr(max(f01))} — " + ("agrees." if allc else "does not agree (some f below the threshold)."))
    for l in ls:
        if l < 1:
            continue
        fm = fl(l)
        srt = sorted(fm)
        dec = all(fm[b] <= fm[a] + 1e-12 for a, b in zip(srt, srt[1:]))
        L.append(f"* ℓ = {lstr(l)}: f falls from {fmt(fm[srt[0]], 2)} (μ = {lstr(srt[0])}) to {fmt(fm[srt[-1]], 2)} "
                 f"(μ = {lstr(srt[-1])})" + (", monotonically" if dec else ", not monotonically") +
                 "; the paper: more friction, more stable columns" + (" — agrees." if dec else "."))
    l40 = [x for x in ls if same(x, 40)]
    if l40:
        fm = fl(l40[0])
        st = fm.get(PAPER_L40_STANDS_MU) if any(same(m, PAPER_L40_STANDS_MU) for m in fm) else None
        parts = [f"f(μ = {lstr(m)}) = {fmt(fm[m], 2)} ({'stands' if fm[m] < PAPER_THRESHOLD else 'collapses'})"
                 for m in sorted(fm)]
        s = (f"* The paper: ℓ = 40 stands at μ = {PAPER_L40_STANDS_MU:g} and collapses at μ = "
             f"{PAPER_L40_COLLAPSES_MU:g} (a = 3). Here " + ", ".join(parts))
        below = [m for m in fm if m < PAPER_L40_STANDS_MU]
        if st is not None and below:
            ok = st < PAPER_THRESHOLD and all(fm[m] >= PAPER_THRESHOLD for m in below if m <= PAPER_L40_COLLAPSES_MU * 1.3)
            s += " — " + ("agrees: it stands at 0.1 and collapses below." if ok else "does not agree in every point.")
        L.append(s + f" μ = {PAPER_L40_COLLAPSES_MU:g} itself is not on the sweep's grid (docs/results.md has it as a "
                 "single run).")
    if not any(same(x, 20) for x in ls):
        L.append(f"* ℓ = 20 (collapses at μ = {PAPER_L20_COLLAPSES_MU:g}, stands at μ = {PAPER_L20_STANDS_MU:g} in the paper) "
                 "was not run.")
    missing = [r for r in sweep["runs"] if not r.done]
    if missing:
        ml = sorted({r.l for r in missing})
        L.append(f"* Not available yet: {len(missing)} run(s) unfinished (ℓ = {', '.join(lstr(x) for x in ml)}).")
    late = []
    for l in ls:
        d = []
        for r in sweep["runs"]:
            if r.done and same(r.l, l):
                x = late_rise(r)
                if isnum(x):
                    d.append((x, r.collapse_duration()))
        if d:
            late.append((l, max(x for x, _ in d), float(np.mean([x for x, _ in d])), min(tt for _, tt in d),
                         max(tt for _, tt in d)))
    if late:
        L.append(f"* Had f stopped changing when the collapse ended (t_max, or at rest)? Rise of f over the last "
                 f"{LATE_FRACTION * 100:.0f}% of each collapse: " + ", ".join(
                     f"mean {fmt(m, 3)}, largest {fmt(x, 3)} (ℓ = {lstr(l)}, collapses of "
                     + (f"{fmt_g(t0, 4)} τ)" if same(t0, t1) else f"{fmt_g(t0, 4)}–{fmt_g(t1, 4)} τ)")
                     for l, x, m, t0, t1 in late) + ". The right panel shows f(t) of the longest rods.")
    L.append("")
    return L


def section_fig5(ctx, sweep, agg):
    L = ["## Fig. 5: stability line μ_c(ℓ)", ""]
    if not agg or not agg["mu_c"]:
        return L + ["Not available yet: no sweep run has finished its collapse.", ""]
    rows = sorted(agg["mu_c"], key=lambda r: num(r["l"]))
    fig, ax = plt.subplots(figsize=(5.5, 4))
    keys = ("l", "mu_c", "mu_c_lo", "mu_c_hi", "mu_left", "mu_right", "mu_min", "mu_max")
    figures.mu_c_line(ax, [dict({k: num(r.get(k, "nan")) for k in keys}, flag=r.get("flag", "")) for r in rows])
    # the paper's brackets
    ax.plot([40, 40], [PAPER_L40_COLLAPSES_MU, PAPER_L40_STANDS_MU], c="0.5", lw=6, alpha=0.4,
            solid_capstyle="butt", label="paper: bracket of μ_c (a = 3 statements)")
    ax.plot([20, 20], [PAPER_L20_COLLAPSES_MU, PAPER_L20_STANDS_MU], c="0.5", lw=6, alpha=0.4, solid_capstyle="butt")
    ax.set_yscale("log")
    ax.set_xlabel("rod length ℓ")
    ax.set_ylabel("μ")
    ax.set_xlim(-2, 45)
    legend(ax, fontsize=8, loc="center left")
    ax.set_title("Fig. 5 (paper): μ_c(ℓ) at f = 0.3 — reduced sweep", fontsize=10)
    name = save(fig, ctx, "fig5_mu_c.png")
    L += [f"![Fig. 5]({ctx.img_link(name)})", ""]
    L += ["| ℓ | μ_c | interval | bracket [μ_left, μ_right] | flag | μ grid |", "|---|---|---|---|---|---|"]
    for r in rows:
        L.append(f"| {lstr(num(r['l']))} | {fmt(num(r['mu_c']), 3)} | [{fmt(num(r['mu_c_lo']), 3)}, "
                 f"{fmt(num(r['mu_c_hi']), 3)}] ({r['err_method'] or '–'}) | [{fmt_g(num(r['mu_left']))}, "
                 f"{fmt_g(num(r['mu_right']))}] | {r['flag']} | {r['n_mu']} values, {fmt_g(num(r['mu_min']))} – "
                 f"{fmt_g(num(r['mu_max']))} |")
    L += ["", "μ_c is the first falling crossing of f = 0.3, interpolated in ln μ (docs/sweep.md); the interval "
          "comes from f ± sem and is statistical only; the bracket shows the grid points around the crossing.", "",
          "The paper says, and what we find:", ""]
    L += mu_c_reading(rows)
    if not any(same(num(r["l"]), 20) for r in rows):
        L.append(f"* ℓ = 20 (paper: {PAPER_L20_COLLAPSES_MU:g} < μ_c ≤ {PAPER_L20_STANDS_MU:g}) was not run.")
    L.append("")
    return L


def mu_c_reading(rows):
    """The paper's statements on mu_c beside ours, one bullet each (markdown lines): mu_c falls with
    l, and l = 40's bracket. rows: the rows of a sweep's mu_c.csv (text
    cells, docs/sweep.md), sorted by l. Shared with scripts/paper_report.py (the paper-size scan)."""
    L = []
    # ordering: l -> lower bound / value of mu_c
    est = []
    for r in rows:
        l, m = num(r["l"]), num(r["mu_c"])
        if isnum(m):
            est.append((l, m, "="))
        elif r["flag"] == "always_collapses":
            est.append((l, num(r["mu_max"]), ">"))
        elif r["flag"] == "always_stands":
            est.append((l, num(r["mu_min"]), "<"))
    if len(est) >= 2:
        # each mu_c as an interval: '=' a value, '>' above the grid (always collapses), '<' below it
        def iv(m, sgn):
            return (m, m) if sgn == "=" else ((m, math.inf) if sgn == ">" else (0.0, m))

        def txt(l, m, sgn):
            return f"μ_c({lstr(l)}) {sgn} {fmt_g(m, 2)}"

        desc, flags = [], []
        for (l1, m1, s1), (l2, m2, s2) in zip(est, est[1:]):
            (lo1, hi1), (lo2, hi2) = iv(m1, s1), iv(m2, s2)
            if lo1 > hi2:
                desc.append(f"{txt(l1, m1, s1)} lies above {txt(l2, m2, s2)}")
                flags.append(True)
            elif hi1 < lo2:
                desc.append(f"{txt(l1, m1, s1)} lies below {txt(l2, m2, s2)}")
                flags.append(False)
            else:
                desc.append(f"{txt(l1, m1, s1)} and {txt(l2, m2, s2)} cannot be ordered on this grid")
                flags.append(None)
        if False in flags:
            v = "does not agree"
        elif None in flags:
            v = "agrees where the grid decides, undecided elsewhere" if True in flags else "cannot be decided on this grid"
        else:
            v = "agrees"
        L.append(f"* μ_c decreases with ℓ: {'; '.join(desc)} — {v}.")
    l40 = [r for r in rows if same(num(r["l"]), 40)]
    if l40:
        r = l40[0]
        m = num(r["mu_c"])
        head = (f"* ℓ = 40: the paper's μ_c lies between {PAPER_L40_COLLAPSES_MU:g} (collapses) and "
                f"{PAPER_L40_STANDS_MU:g} (stands), and Fig. 11 shows μ = {', '.join(f'{x:g}' for x in PAPER_FIG11_MU)} "
                "as close to it. Here ")
        if isnum(m):
            inside = PAPER_L40_COLLAPSES_MU < m < PAPER_L40_STANDS_MU
            L.append(head + f"μ_c = {fmt(m, 3)} (interval {fmt(num(r['mu_c_lo']), 3)}–{fmt(num(r['mu_c_hi']), 3)}) — "
                     + ("inside that bracket." if inside else "outside that bracket."))
        elif r["flag"] == "always_collapses":
            mx = num(r["mu_max"])
            L.append(head + f"it collapses at every μ up to {fmt_g(mx)} — " +
                     ("does not agree (the paper's column stands at 0.1)." if mx >= PAPER_L40_STANDS_MU - 1e-12 else
                      f"no contradiction: the grid ends below μ = {PAPER_L40_STANDS_MU:g}."))
        elif r["flag"] == "always_stands":
            mn = num(r["mu_min"])
            L.append(head + f"it stands at every μ down to {fmt_g(mn)} — " +
                     ("does not agree (the paper's column collapses at 0.04)." if mn <= PAPER_L40_COLLAPSES_MU + 1e-12 else
                      "no contradiction: μ_c < " + fmt_g(mn) + "."))
        else:
            L.append(head + f"the crossing is flagged `{r['flag']}`.")
    return L


def profile_available(prof):
    return {l: p for l, p in prof.items() if p.get("dir")}


def missing_profile_lines(ctx, prof, sweep):
    L = []
    for l, p in sorted(prof.items()):
        nu, nt = len(p["used"]), len(p["runs"])
        if nu < nt:
            L.append(f"* ℓ = {lstr(l)}: {nu} of {nt} settled states at μ = {lstr(ctx.profile_mu)} available"
                     + (" — not available yet." if nu == 0 else "; the rest not available yet."))
    return L


def settled_contacts_note(ctx, prof):
    srcs = []
    for l, p in sorted(profile_available(prof).items()):
        for r in p["meta"].get("analyze", {}).get("runs", []):
            srcs.append(r.get("contacts", ""))
    if not srcs:
        return []
    n_dump = sum("contact dump" in s for s in srcs)
    txt = (f"Settled contacts: {n_dump} of {len(srcs)} pooled states use the runner's `settle.contacts.dump` "
           "(tangential springs and sliding flags included), given to `rodpile analyze` as the contact dump of the "
           f"settled step in a shadow run directory (`{ctx.rel(os.path.join(ctx.work, 'shadow'))}/`).")
    if n_dump < len(srcs):
        txt += (f" The other {len(srcs) - n_dump} were recomputed by the engine with zero tangential springs, so their "
                "f_t is not meaningful.")
    return [txt, ""]


def profiles_missing(ctx, prof, sweep):
    """The lines of a settled-profile section (Figs. 6, 7, 9) when no pooled state exists yet."""
    return ([f"Not available yet: no settled state at μ = {lstr(ctx.profile_mu)} in the sweep.", ""]
            + missing_profile_lines(ctx, prof, sweep) + [""])


def section_fig6(ctx, prof, sweep):
    L = ["## Fig. 6: orientation P(cos θ) of the settled column", ""]
    av = profile_available(prof)
    if not av:
        return L + profiles_missing(ctx, prof, sweep)
    col = colors_for(list(av))
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ops = {}
    curves = []
    for l, p in sorted(av.items()):
        o = read_csv(os.path.join(p["dir"], "settled", "orientation.csv"))
        s = scalars(os.path.join(p["dir"], "settled"))
        ops[l] = (s.get("order_parameter"), s.get("order_parameter_err"), s.get("N"), len(p["used"]),
                  (read_json(os.path.join(p["dir"], "settled", "summary.json")).get("scalars_std", {}) or {}).get("order_parameter"))
        curves.append((o["cos"], o["density"], f"ℓ = {lstr(l)}: 1−3⟨cos²θ⟩ = {fmt(ops[l][0], 3)}", col[l]))
    figures.orientation(ax, curves)
    legend(ax, fontsize=8)
    ax.set_title(f"Fig. 6 (paper): settled, μ = {lstr(ctx.profile_mu)}, pooled over seeds", fontsize=10)
    name = save(fig, ctx, "fig6_orientation.png")
    L += [f"![Fig. 6]({ctx.img_link(name)})", ""]
    L += ["| ℓ | runs pooled | order parameter 1 − 3⟨cos²θ⟩ | spread between runs (std) |", "|---|---|---|---|"]
    for l, (op, err, n, nr, sd) in sorted(ops.items()):
        L.append(f"| {lstr(l)} | {nr} | {pm(op, err)} | {fmt(sd, 3)} |")
    L += ["", "The ± is the standard error over the rods of the pooled states (docs/analysis.md).", "",
          "The paper says, and what we find:", ""]
    if 40 in ops or any(same(l, 40) for l in ops):
        l40 = [l for l in ops if same(l, 40)][0]
        op = ops[l40][0]
        L.append(f"* ℓ = 40: order parameter ≈ {PAPER_ORDER_L40:g} (moderately planar). Here {fmt(op, 3)} — "
                 + ("agrees within 0.05." if isnum(op) and abs(op - PAPER_ORDER_L40) <= 0.05 else
                    "differs by more than 0.05."))
    ls = sorted(ops)
    if len(ls) >= 2:
        v = [ops[l][0] for l in ls]
        inc = all(b > a for a, b in zip(v, v[1:]))
        errs = [ops[l][1] for l in ls]
        unresolved = [f"ℓ = {lstr(l1)} to {lstr(l2)}" for l1, l2, a, b, e1, e2 in zip(ls, ls[1:], v, v[1:], errs, errs[1:])
                      if not (isnum(e1) and isnum(e2) and abs(b - a) > math.hypot(e1, e2))]
        L.append(f"* Shorter rods: smaller order parameter. Here {', '.join(f'{fmt(x, 3)} (ℓ = {lstr(l)})' for l, x in zip(ls, v))} — "
                 + ("rising with ℓ, agrees" if inc else "not rising with ℓ throughout")
                 + ("." if not unresolved else f" (the step from {', '.join(unresolved)} is within the combined standard "
                                               "errors)."))
    hz = []
    for l, p in sorted(av.items()):
        o = read_csv(os.path.join(p["dir"], "settled", "orientation.csv"))
        hz.append((l, band_mean(o["cos"], o["density"], o["cos_hi"] - o["cos_lo"], (0.0, 0.2)),
                   band_mean(o["cos"], o["density"], o["cos_hi"] - o["cos_lo"], (0.8, 1.0001))))
    enr = all(isnum(a) and isnum(b) and a > 1 > b for _, a, b in hz)
    L.append("* The settled state is anisotropic with more rods towards the horizontal (isotropic: P = 1). Here the "
             "mean P for |cos θ| < 0.2 (near horizontal) vs > 0.8 (near vertical): "
             + ", ".join(f"{fmt(a, 2)} vs {fmt(b, 2)} (ℓ = {lstr(l)})" for l, a, b in hz)
             + (" — agrees." if enr else " — not for every ℓ."))
    L += missing_profile_lines(ctx, prof, sweep)
    L.append("")
    return L


def section_fig7(ctx, prof, sweep):
    L = ["## Fig. 7: side and end contacts per rod versus h/h_max (settled)", ""]
    av = {l: p for l, p in profile_available(prof).items() if l >= 1}
    prof = {l: p for l, p in prof.items() if l >= 1}
    L += ["Rods only (ℓ ≥ 1): for near-spheres every contact lies at a cap, so the side/end split means nothing.", ""]
    if not av:
        return L + profiles_missing(ctx, prof, sweep)
    col = colors_for(list(av))
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    res = {}
    for l, p in sorted(av.items()):
        c = read_csv(os.path.join(p["dir"], "settled", "contacts_profile.csv"))
        s = scalars(os.path.join(p["dir"], "settled"))
        x, w = c["h_over_hmax"], c["rods"]
        figures.contacts_side_end(axs[0], axs[1], [(x, c["side_per_rod"], c["end_per_rod"], w, f"ℓ = {lstr(l)}", col[l])])
        res[l] = dict(top=band_mean(x, c["side_per_rod"], w, TOP_BAND), deep=band_mean(x, c["side_per_rod"], w, BOTTOM_BAND),
                      floor=band_mean(x, c["side_per_rod"], w, FLOOR_BAND),
                      end=s.get("end_per_rod"), side=s.get("side_per_rod"), z=s.get("z_per_rod"),
                      both=s.get("frac_both_ends"), iso=s.get("z_isostatic_8_2f"))
    axs[0].axhspan(*PAPER_SIDE_TOP, color="0.5", alpha=0.25, label="paper near the top: 7–7.5")
    legend(axs[0], fontsize=8)
    for l, v in PAPER_END_PER_ROD.items():
        axs[1].axhline(v, ls=":", c="0.4", lw=1)
        axs[1].text(0.02, v, f" paper, all heights, ℓ = {l}", fontsize=7, va="bottom", transform=axs[1].get_yaxis_transform())
    legend(axs[1], fontsize=8)
    fig.suptitle(f"Fig. 7 (paper): contacts per rod vs height, settled, μ = {lstr(ctx.profile_mu)}, pooled over seeds",
                 fontsize=11)
    name = save(fig, ctx, "fig7_contacts.png")
    L += [f"![Fig. 7]({ctx.img_link(name)})", ""]
    L += [f"| ℓ | side per rod, near the top ({TOP_BAND[0]:g} ≤ h/h_max < {TOP_BAND[1]:g}) | side per rod, deep "
          f"({BOTTOM_BAND[0]:g} ≤ h/h_max < {BOTTOM_BAND[1]:g}) | side per rod, floor layer (h/h_max < {FLOOR_BAND[1]:g}) "
          "| side per rod, all | end per rod, all | z = side + end | fraction with end "
          "contacts at both ends f | 8 + 2f |", "|---|---|---|---|---|---|---|---|---|"]
    for l, r in sorted(res.items()):
        L.append(f"| {lstr(l)} | {fmt(r['top'], 2)} | {fmt(r['deep'], 2)} | {fmt(r['floor'], 2)} | {fmt(r['side'], 2)} | {fmt(r['end'], 3)} | "
                 f"{fmt(r['z'], 2)} | {fmt(r['both'], 3)} | {fmt(r['iso'], 2)} |")
    L += ["", "Per-rod profiles bin a rod by the height of its centre; bins are pooled over the runs "
          "(docs/analysis.md). The top bins (h/h_max ≥ 0.9) hold the rods of the free surface and are left out of "
          "the 'near the top' value; the floor layer, where floor contacts take the place of side contacts, is left "
          "out of the 'deep' value and shown apart.", "", "The paper says, and what we find:", ""]
    rods = res
    if rods:
        inside = [(PAPER_SIDE_TOP[0] - SIDE_TOL <= r["top"] <= PAPER_SIDE_TOP[1] + SIDE_TOL) if isnum(r["top"]) else None
                  for r in rods.values()]
        L.append(f"* Near the top every ℓ has about {PAPER_SIDE_TOP[0]:g}–{PAPER_SIDE_TOP[1]:g} side contacts per rod. "
                 "Here (rods, ℓ ≥ 1): " + ", ".join(f"{fmt(r['top'], 2)} (ℓ = {lstr(l)})" for l, r in sorted(rods.items())) + " — "
                 + verdict(inside, f"within our tolerance of {SIDE_TOL:g} of that range.",
                           f"not all within our tolerance of {SIDE_TOL:g} of that range.")[3:])
        up = [lstr(l) for l, r in sorted(rods.items()) if isnum(r["deep"] - r["top"]) and r["deep"] > r["top"]]
        down = [lstr(l) for l, r in sorted(rods.items()) if isnum(r["deep"] - r["top"]) and r["deep"] <= r["top"]]
        L.append("* Side contacts increase with depth (h → 0), more strongly for longer rods. Here deep − top = "
                 + ", ".join(f"{fmt(r['deep'] - r['top'], 2)} (ℓ = {lstr(l)})" for l, r in sorted(rods.items()))
                 + (" — increases with depth for every ℓ." if not down else
                    f" — increases with depth at ℓ = {', '.join(up)}, not at ℓ = {', '.join(down)}." if up else
                    " — no increase with depth."))
    for lp, v in sorted(PAPER_END_PER_ROD.items()):
        m = [l for l in res if same(l, lp)]
        if m:
            e = res[m[0]]["end"]
            L.append(f"* End contacts per rod at ℓ = {lp}: paper ≈ {v:g}. Here {fmt(e, 3)} — "
                     + ("within 30%." if isnum(e) and abs(e - v) <= 0.3 * v else "differs by more than 30%."))
        else:
            L.append(f"* End contacts per rod at ℓ = {lp}: paper ≈ {v:g}; ℓ = {lp} not available here.")
    lr = sorted(l for l in rods if isnum(rods[l]["end"]) and rods[l]["end"] > 0)
    if len(lr) >= 2:
        a, b = lr[0], lr[-1]
        expo = math.log(rods[b]["end"] / rods[a]["end"]) / math.log(b / a)
        L.append(f"* End contacts fall roughly as 1/ℓ: from ℓ = {lstr(a)} to ℓ = {lstr(b)} they fall by a factor "
                 f"{fmt(rods[a]['end'] / rods[b]['end'], 2)} (1/ℓ: {fmt(b / a, 2)}), an exponent of {fmt(expo, 2)} "
                 "(paper: −1).")
    L += missing_profile_lines(ctx, prof, sweep)
    L.append("")
    return L


def section_fig9(ctx, prof, sweep):
    L = ["## Fig. 9: contact forces and vertical pressure versus height (settled)", ""]
    av = profile_available(prof)
    if not av:
        return L + profiles_missing(ctx, prof, sweep)
    col = colors_for(list(av))
    fig, axs = plt.subplots(1, 3, figsize=(13, 4))
    res = {}
    for l, p in sorted(av.items()):
        fp = read_csv(os.path.join(p["dir"], "settled", "forces_profile.csv"))
        pp = read_csv(os.path.join(p["dir"], "settled", "pressure_profile.csv"))
        x, w = fp["h_over_hmax"], fp["contacts"]
        ok = w > 0
        depth = 1.0 - x
        fn, ftm = fp["fn_mean"], fp["ft_over_mu"]
        figures.forces(axs[0], [(x, fn, ftm, w, f"ℓ = {lstr(l)}", col[l])])
        if l >= 1:  # the same per unit length
            figures.forces(axs[1], [(x, fn / l, ftm / l, w, f"ℓ = {lstr(l)} (÷ ℓ)", col[l])])
        xp_ = pp["h_over_hmax"]
        with np.errstate(divide="ignore", invalid="ignore"):
            p_base = pp["hydrostatic"] / (1.0 - xp_)  # rho_m g h_max, the same in every bin
        p_base = float(np.nanmedian(p_base[np.isfinite(p_base)])) if np.isfinite(p_base).any() else math.nan
        axs[2].plot(xp_, pp["sigma_zz"] / p_base, "o", ms=3, color=col[l], label=f"ℓ = {lstr(l)}")
        band = (x >= FIT_BAND[0]) & (x < FIT_BAND[1]) & ok
        sl_fn, ic_fn = fit_slope(depth[band], fn[band])
        r2_fn = r_squared(depth[band], fn[band])
        sl_ft, _ = fit_slope(depth[band], ftm[band])
        xp = pp["h_over_hmax"]
        bp = (xp >= FIT_BAND[0]) & (xp < FIT_BAND[1])
        sl_p, _ = fit_slope(pp["hydrostatic"][bp], pp["sigma_zz"][bp], through_origin=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = band_mean(x, ftm / fn, w, FIT_BAND)
        res[l] = dict(sl_fn=sl_fn, ic_fn=ic_fn, r2=r2_fn, sl_ft=sl_ft, sl_p=sl_p, ratio=ratio, fn_mid=band_mean(x, fn, w, (0.4, 0.6)),
                      mob=band_mean(x, fp["mobilised"], w, FIT_BAND), slid=band_mean(x, fp["sliding_fraction"], w, FIT_BAND),
                      hmax=scalars(os.path.join(p["dir"], "settled")).get("h_max"))
    legend(axs[0], fontsize=7)
    axs[0].set_title("⟨|f_n|⟩ (solid) and ⟨|f_t|⟩/μ (dashed)", fontsize=9)
    axs[1].set_ylabel("force / ℓ [k_n]")
    axs[1].set_title("divided by ℓ (rods only): with f ∝ ℓ they coincide", fontsize=9)
    legend(axs[1], fontsize=7)
    axs[2].plot([0, 1], [1, 0], "k:", lw=1, label="p_v = ρ_m g (h_max − h)")
    axs[2].set_xlabel("h / h_max")
    axs[2].set_ylabel("σ_zz / (ρ_m g h_max)")
    legend(axs[2], fontsize=7)
    axs[2].set_title("vertical stress vs the hydrostatic law", fontsize=9)
    fig.suptitle(f"Fig. 9 (paper): contact forces vs height, settled, μ = {lstr(ctx.profile_mu)}, pooled over seeds",
                 fontsize=11)
    name = save(fig, ctx, "fig9_forces.png")
    L += [f"![Fig. 9]({ctx.img_link(name)})", ""]
    L += ["| ℓ | h_max [d] | ⟨f_n⟩ at mid-height (0.4–0.6) | slope of ⟨f_n⟩ vs 1 − h/h_max | slope of ⟨f_t⟩/μ | "
          "⟨f_t⟩/μ over ⟨f_n⟩ | mobilised ⟨f_t/(μ f_n)⟩ | sliding fraction | σ_zz / p_v (fit) |",
          "|---|---|---|---|---|---|---|---|---|"]
    for l, r in sorted(res.items()):
        L.append(f"| {lstr(l)} | {fmt(r['hmax'], 1)} | {fmt_g(r['fn_mid'], 3)} | {fmt_g(r['sl_fn'], 3)} | "
                 f"{fmt_g(r['sl_ft'], 3)} | {fmt(r['ratio'], 2)} | {fmt(r['mob'], 2)} | {fmt(r['slid'], 3)} | "
                 f"{fmt(r['sl_p'], 3)} |")
    L += ["", f"Fits and means over the bins with {FIT_BAND[0]:g} ≤ h/h_max < {FIT_BAND[1]:g} (rod–rod contacts, "
          "binned by the height of the contact point; σ_zz of horizontal slabs, fitted through the origin "
          "against ρ_m g (h_max − h)).", "", "The paper says, and what we find:", ""]
    rres = {l: r for l, r in res.items() if l >= 1}  # the paper's statements are about rods
    if rres:
        L.append("* Forces grow linearly with depth: " + ", ".join(
            f"slope {fmt_g(r['sl_fn'], 3)}, intercept {fmt_g(r['ic_fn'], 2)}, R² = {fmt(r['r2'], 2)} (ℓ = {lstr(l)})"
            for l, r in sorted(rres.items()))
            + verdict([(r["sl_fn"] > 0) if isnum(r["sl_fn"]) else None for r in rres.values()],
                      "⟨f_n⟩ rises with depth for every ℓ.", "not for every ℓ."))
        L.append("* ⟨f_t⟩/μ is of the order of ⟨f_n⟩ but somewhat smaller, so contacts are not sliding. Here "
                 "⟨f_t⟩/μ over ⟨f_n⟩: " + ", ".join(f"{fmt(r['ratio'], 2)} with a sliding fraction of "
                                                       f"{fmt(r['slid'], 3)} (ℓ = {lstr(l)})" for l, r in sorted(rres.items()))
                 + verdict([(r["ratio"] < 1 and r["slid"] < SMALL_SLIDING) if isnum(r["ratio"]) and isnum(r["slid"])
                            else None for r in rres.values()], "agrees.", "not for every ℓ."))
    for l, r in sorted(res.items()):
        if l < 1:
            L.append(f"* Near-spheres (ℓ = {lstr(l)}, not in the paper's figure): ⟨f_t⟩/μ over ⟨f_n⟩ = "
                     f"{fmt(r['ratio'], 2)}, sliding fraction {fmt(r['slid'], 3)}.")
    rods = sorted(l for l in res if l >= 1 and isnum(res[l]["sl_fn"]) and res[l]["sl_fn"] > 0)
    if len(rods) >= 2:
        a, b = rods[0], rods[-1]
        q = res[b]["sl_fn"] / res[a]["sl_fn"]
        qm = res[b]["fn_mid"] / res[a]["fn_mid"]
        e = math.log(q) / math.log(b / a)
        hq = res[b]["hmax"] / res[a]["hmax"] if isnum(res[b]["hmax"]) and isnum(res[a]["hmax"]) else math.nan
        L.append(f"* f_{{n,t}} ∝ ℓ (exponent {PAPER_FORCE_EXPONENT:g}): from ℓ = {lstr(a)} to ℓ = {lstr(b)} the slope of ⟨f_n⟩ "
                 f"grows by {fmt(q, 2)} and ⟨f_n⟩ at mid-height by {fmt(qm, 2)} (∝ ℓ: {fmt(b / a, 2)}), an exponent of "
                 f"{fmt(e, 2)}" + (" — agrees within 0.3." if abs(e - PAPER_FORCE_EXPONENT) <= 0.3 else " — differs by more than 0.3.")
                 + f" Our columns also differ in height by {fmt(hq, 2)}× (a = 1 and L_x grows with ℓ), so part of this is "
                 f"the larger weight above: per unit column height the slope grows by {fmt(q / hq, 2)}. The paper's "
                 "boxes (L_x > 3ℓ) grow with ℓ as well.")
    pv = [r["sl_p"] for r in res.values() if isnum(r["sl_p"])]
    if pv:
        close = all(abs(v - 1) <= 0.05 for v in pv)
        L.append("* The vertical pressure follows p_v = ρ_m g (h_max − h), independent of ℓ: σ_zz/p_v = "
                 + ", ".join(f"{fmt(r['sl_p'], 3)} (ℓ = {lstr(l)})" for l, r in sorted(res.items()))
                 + (" — within 5% for every ℓ." if close else " — not within 5% for every ℓ."))
    L += missing_profile_lines(ctx, prof, sweep)
    L.append("")
    L += settled_contacts_note(ctx, prof)
    return L


def collapse_sources(ctx, central):
    """Finished single runs of length collapse_l, with their analysis (None when unavailable)."""
    return [r for r in central if same(r.l, ctx.collapse_l) and r.done]


def section_fig11(ctx, central, cen_an):
    L = [f"## Fig. 11: centres of mass at t ≈ {PAPER_T_INTERMEDIATE:g} and at the end, and local strain (ℓ = "
         f"{lstr(ctx.collapse_l)})", ""]
    runs = [r for r in collapse_sources(ctx, central) if cen_an.get(r.id)]
    if not runs:
        return L + [f"Not available yet: no finished single run with ℓ = {lstr(ctx.collapse_l)} and trajectory frames "
                    f"in `{ctx.rel(ctx.central)}`.", ""]
    runs.sort(key=lambda r: -r.mu)
    panels = []
    for r in runs:
        an = cen_an[r.id]
        fr = nearest_frame(an["dir"], PAPER_T_INTERMEDIATE)
        fin = os.path.join(an["dir"], "final")
        if fr is None or not os.path.isfile(os.path.join(fin, "com.csv")):
            continue
        z0 = an["meta"].get("z0", 0.0)
        a = read_csv(os.path.join(fr[1], "com.csv"))
        b = read_csv(os.path.join(fin, "com.csv"))
        st = read_csv(os.path.join(fr[1], "strain.csv")) if os.path.isfile(os.path.join(fr[1], "strain.csv")) else None
        s0 = scalars(os.path.join(an["dir"], "settled"))
        panels.append(dict(r=r, t=fr[0], tf=read_json(os.path.join(fin, "summary.json")).get("time"),
                           a=a, b=b, z0=z0, st=st, hmax=s0.get("h_max"), fa=scalars(fr[1]).get("f_out"),
                           fb=scalars(fin).get("f_out"), y_lo=an["meta"].get("y_lo"), y_hi=an["meta"].get("y_hi")))
    if not panels:
        return L + ["Not available yet: the analysis has no frame near t = 1000 or no final frame.", ""]
    n = len(panels)
    fig = plt.figure(figsize=(12, 2.6 * n + 1.2))
    gs = fig.add_gridspec(n, 2, width_ratios=[3, 1])
    side_axes = [fig.add_subplot(gs[k, 0]) for k in range(n)]
    strain_ax = fig.add_subplot(gs[:, 1])
    ys = [v for P in panels for v in list(P["a"]["y"]) + list(P["b"]["y"])]
    hs = [v for P in panels for v in list(P["a"]["z"] - P["z0"]) + list(P["b"]["z"] - P["z0"])]
    stats = []
    for ax, P in zip(side_axes, panels):
        walls = (P["y_lo"], P["y_hi"]) if isnum(P["y_lo"]) and isnum(P["y_hi"]) else None
        figures.side_view(ax, (P["a"]["y"], P["a"]["z"] - P["z0"], f"t = {fmt_g(P['t'], 5)}"),
                          (P["b"]["y"], P["b"]["z"] - P["z0"], f"end, t = {fmt_g(P['tf'], 5)}"), walls)
        ax.set_xlim(min(ys) - 2, max(ys) + 2)
        ax.set_ylim(min(0.0, min(hs)) - 1, max(hs) + 2)
        ax.set_title(f"μ = {lstr(P['r'].mu)}: f = {fmt(P['fa'], 2)} at t ≈ {fmt_g(P['t'], 5)}, {fmt(P['fb'], 2)} at the end; "
                     "dashed: the box before the walls went", fontsize=9)
        legend(ax, fontsize=7, markerscale=3, loc="upper right")
        # displacement between t ~ 1000 and the end, by height at t ~ 1000
        ida = {int(i): k for k, i in enumerate(P["a"]["id"])}
        idx = [(ida[int(i)], k) for k, i in enumerate(P["b"]["id"]) if int(i) in ida]
        ia = np.array([p for p, _ in idx])
        ib = np.array([q for _, q in idx])
        disp = np.sqrt(sum((P["b"][c][ib] - P["a"][c][ia]) ** 2 for c in ("x", "y", "z")))
        h = P["a"]["z"][ia] - P["z0"]
        hm = P["hmax"]
        low = h < hm / 3
        high = h > 2 * hm / 3
        sh_low = sh_high = math.nan
        if P["st"] is not None:
            v = P["st"]["valid"] > 0
            href = P["st"]["z_ref"] - P["z0"]
            sh = P["st"]["shear"]
            if (v & (href < hm / 3)).any():
                sh_low = float(np.median(sh[v & (href < hm / 3)]))
            if (v & (href > 2 * hm / 3)).any():
                sh_high = float(np.median(sh[v & (href > 2 * hm / 3)]))
        stats.append(dict(mu=P["r"].mu, t=P["t"], tf=P["tf"], fa=P["fa"], fb=P["fb"],
                          d_low=float(np.median(disp[low])) if low.any() else math.nan,
                          d_high=float(np.median(disp[high])) if high.any() else math.nan,
                          sh_low=sh_low, sh_high=sh_high, hmax=hm))
    ax = strain_ax
    cm = colors_for([P["r"].mu for P in panels])
    for P in panels:
        if P["st"] is None:
            continue
        v = P["st"]["valid"] > 0
        href = P["st"]["z_ref"][v] - P["z0"]
        sh = P["st"]["shear"][v]
        edges = np.linspace(0, max(P["hmax"], float(np.max(href))) + 1e-9, 11)
        mids, med = [], []
        for lo, hi in zip(edges[:-1], edges[1:]):
            m = (href >= lo) & (href < hi)
            if m.sum() >= 5:
                mids.append(0.5 * (lo + hi))
                med.append(float(np.median(sh[m])))
        ax.plot(med, mids, "o-", ms=3, color=cm[P["r"].mu], label=f"μ = {lstr(P['r'].mu)}")
    ax.set_xscale("log")
    ticks = [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20]
    lo, hi = ax.get_xlim()
    ax.set_xticks([t for t in ticks if lo <= t <= hi])
    ax.set_xticklabels([f"{t:g}" for t in ticks if lo <= t <= hi])
    ax.minorticks_off()
    ax.set_xlabel(f"median shear strain at t ≈ {PAPER_T_INTERMEDIATE:g}")
    ax.set_ylabel("h of the rod in the settled column [d]")
    legend(ax, fontsize=8)
    ax.set_title("local strain vs height", fontsize=9)
    fig.suptitle(f"Fig. 11 (paper): centres of mass, ℓ = {lstr(ctx.collapse_l)}, at t ≈ {PAPER_T_INTERMEDIATE:g} (red) and "
                 f"at the end (black); paper: t = {PAPER_T_INTERMEDIATE:g} and {PAPER_T_LATE:g}", fontsize=10)
    name = save(fig, ctx, "fig11_com_strain.png")
    L += [f"![Fig. 11]({ctx.img_link(name)})", ""]
    L += ["| run | μ | frame t | end t | f at t | f at the end | median move t → end, lower third | upper third | "
          "median shear strain at t, lower third | upper third |", "|---|---|---|---|---|---|---|---|---|---|"]
    for P, s in zip(panels, stats):
        L.append(f"| `{P['r'].id}` | {lstr(s['mu'])} | {fmt_g(s['t'], 5)} | {fmt_g(s['tf'], 5)} | {fmt(s['fa'], 3)} | "
                 f"{fmt(s['fb'], 3)} | {fmt_d(s['d_low'])} | {fmt_d(s['d_high'])} | {fmt(s['sh_low'], 3)} | "
                 f"{fmt(s['sh_high'], 3)} |")
    L += ["", "Thirds of the settled column height h_max: for the move, by the rod's height at t; for the strain, "
          "by its height in the settled column (the strain reference; the von Mises shear strain of "
          "docs/analysis.md). Times are counted from the wall removal.", "", "The paper says, and what we find:", ""]
    L.append("* Near μ_c the bottom of the column is solid: rods there hardly move between the two snapshots "
             "(red and black overlap), while rods fall from the top. Here the median move from t to the end of the "
             "lower third vs the upper third: "
             + ", ".join(f"{fmt_d(s['d_low'])} vs {fmt_d(s['d_high'])} (μ = {lstr(s['mu'])})" for s in stats)
             + verdict([less(s["d_low"], s["d_high"]) for s in stats], "the bottom moves less in every run.",
                       "not in every run."))
    L.append("* The same in the strain since the wall removal: the bottom is deformed least, the top (where rods "
             "slide off) most. Median shear strain of the lower vs the upper third: "
             + ", ".join(f"{fmt(s['sh_low'], 3)} vs {fmt(s['sh_high'], 3)} (μ = {lstr(s['mu'])})" for s in stats)
             + verdict([less(s["sh_low"], s["sh_high"]) for s in stats], "agrees.", "not in every run."))
    mus = [P["r"].mu for P in panels]
    L.append(f"* The paper's panels are μ = {', '.join(f'{x:g}' for x in PAPER_FIG11_MU)}, all close to μ_c, followed to "
             f"t = {PAPER_T_LATE:g}; ours are μ = {', '.join(lstr(m) for m in mus)} and end at t = "
             f"{', '.join(fmt_g(s['tf'], 5) for s in stats)}.")
    L.append("")
    return L


def section_fig12(ctx, central, cen_an):
    L = [f"## Fig. 12: fraction of sliding contacts versus height at t ≈ {PAPER_T_INTERMEDIATE:g} (ℓ = "
         f"{lstr(ctx.collapse_l)})", ""]
    runs = [r for r in collapse_sources(ctx, central) if cen_an.get(r.id)]
    if not runs:
        return L + [f"Not available yet: no finished single run with ℓ = {lstr(ctx.collapse_l)} and trajectory contact "
                    f"dumps in `{ctx.rel(ctx.central)}`.", ""]
    runs.sort(key=lambda r: -r.mu)
    cm = colors_for([r.mu for r in runs])
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    stats = []
    for r in runs:
        an = cen_an[r.id]
        fr = nearest_frame(an["dir"], PAPER_T_INTERMEDIATE)
        if fr is None or not os.path.isfile(os.path.join(fr[1], "sliding_z.csv")):
            continue
        c = read_csv(os.path.join(fr[1], "sliding_z.csv"))
        figures.sliding_z(ax, [(c["z"], c["sliding_fraction"], c.get("slipping_fraction"), c["contacts"],
                                f"μ = {lstr(r.mu)}", cm[r.mu])])
        s = scalars(fr[1])
        hm = scalars(os.path.join(an["dir"], "settled")).get("h_max")
        z, w, f = c["z"], c["contacts"], c["sliding_fraction"]
        src = (read_json(os.path.join(an["dir"], "meta.json")).get("analyze", {}).get("frames", {})
               .get(os.path.basename(fr[1]), {}).get("contacts", ""))
        stats.append(dict(r=r, t=fr[0], all=s.get("sliding_fraction"), low=band_mean(z, f, w, (0, hm / 2)),
                          top=band_mean(z, f, w, (0.75 * hm, math.inf)), hm=hm, src=src,
                          fa=s.get("f_out")))
    if not stats:
        return L + ["Not available yet: no analysed frame near t = 1000 with a sliding profile.", ""]
    legend(ax, fontsize=8)
    ax.set_title(f"Fig. 12 (paper): f_sl(z) at t ≈ {PAPER_T_INTERMEDIATE:g}, ℓ = {lstr(ctx.collapse_l)}", fontsize=10)
    name = save(fig, ctx, "fig12_sliding.png")
    L += [f"![Fig. 12]({ctx.img_link(name)})", ""]
    L += ["| run | μ | frame t | f at t | f_sl, all rod–rod contacts | f_sl, z < h_max/2 | f_sl, z ≥ 3/4 h_max | "
          "contacts from |", "|---|---|---|---|---|---|---|---|"]
    for s in stats:
        src = "contact dump" if "contact dump" in s["src"] else ("engine (springs zero)" if s["src"] else "–")
        L.append(f"| `{s['r'].id}` | {lstr(s['r'].mu)} | {fmt_g(s['t'], 5)} | {fmt(s['fa'], 3)} | {fmt(s['all'], 3)} | "
                 f"{fmt(s['low'], 3)} | {fmt(s['top'], 3)} | {src} |")
    L += ["", "h_max is that of the settled column; bins of 5 d in z, contact-weighted means.", "",
          "The paper says, and what we find:", ""]
    if len(stats) >= 2:
        ss = sorted(stats, key=lambda s: s["r"].mu)
        inc = all(isnum(a["all"]) and isnum(b["all"]) and a["all"] > b["all"] for a, b in zip(ss, ss[1:]))
        L.append("* The fraction of sliding contacts increases with decreasing μ; stable columns (higher μ) have a very "
                 "small one. Here f_sl = " + ", ".join(f"{fmt(s['all'], 3)} (μ = {lstr(s['r'].mu)})" for s in ss)
                 + (" — rises as μ falls." if inc else " — does not rise as μ falls."))
    for s in stats:
        if isnum(s["fa"]) and s["fa"] < PAPER_THRESHOLD and isnum(s["all"]):
            small = s["all"] < SMALL_SLIDING
            L.append(f"* A standing column (f < {PAPER_THRESHOLD:g}) should have very few sliding contacts (taken here as "
                     f"f_sl < {SMALL_SLIDING:g}). μ = {lstr(s['r'].mu)} stands (f = {fmt(s['fa'], 2)} at t ≈ "
                     f"{fmt_g(s['t'], 5)}) with f_sl = {fmt(s['all'], 3)} — "
                     + ("agrees." if small else "does not agree: a large share of its contacts are at the Coulomb cap."))
    L.append("* In the upper part of every column many contacts slide (erosion): top quarter vs lower half "
             + ", ".join(f"{fmt(s['top'], 3)} vs {fmt(s['low'], 3)} (μ = {lstr(s['r'].mu)})" for s in stats)
             + verdict([less(s["low"], s["top"]) for s in stats], "more slide at the top in every run.",
                       "not in every run."))
    L.append("* Sliding contacts count those at the Coulomb cap |f_t| = μ|f_n| (docs/analysis.md). The paper's panels add "
             f"μ = {', '.join(f'{x:g}' for x in PAPER_FIG11_MU)} near μ_c; we have μ = "
             f"{', '.join(lstr(s['r'].mu) for s in stats)} only.")
    L.append("")
    return L


def section_differences(ctx, sweep, central, prof):
    L = ["## Differences from the paper", ""]
    rs = [r for r in (sweep["runs"] if sweep else []) if r.summary is not None]
    if rs:
        Ns = sorted({r.N for r in rs})
        As = sorted({r.aspect for r in rs if isnum(r.aspect)})
        L.append(f"* **N**: {', '.join(str(n) for n in Ns)} rods in the sweep instead of the paper's {PAPER_N[0]} … "
                 f"{PAPER_N[1]}; the single runs use " + ", ".join(f"{r.N} (`{r.id}`)" for r in central) + "."
                 if central else
                 f"* **N**: {', '.join(str(n) for n in Ns)} rods in the sweep instead of the paper's {PAPER_N[0]} … {PAPER_N[1]}.")
        L.append(f"* **Column aspect a = L_z/L_x**: {', '.join(fmt_g(a) for a in As)} everywhere. The paper's Fig. 4–5 "
                 f"scan uses a = {PAPER_A_FIG45} as we do, but Table 1, Figs. 6–9 and 11–12 use a = {PAPER_A_SETTLED}: our "
                 "settled columns are a third as tall, so the weight above a rod, and with it the forces of Fig. 9 and "
                 "the compaction of Table 1, are smaller.")
        lxl = sorted({(r.l, r.lx / r.l) for r in rs if r.l >= 1 and isnum(r.lx)})
        if lxl:
            L.append("* **Box width**: L_x/ℓ = " + ", ".join(f"{fmt(q, 2)} (ℓ = {lstr(l)})" for l, q in lxl)
                     + f", below the paper's > {PAPER_LX_OVER_L:g} (our minimum is the neighbour list's L_x ≥ "
                     "2(ℓ + d + skin)).")
        ph = {}
        for r in rs:
            ph.setdefault(r.l, set()).add(r.phi0)
        paper_p0 = {}
        for l, p0, _, _ in PAPER_TABLE1:
            paper_p0.setdefault(l, []).append(p0)
        items = []
        for l, s in sorted(ph.items()):
            pp = paper_p0.get(int(l)) if l >= 1 and float(l).is_integer() else None
            items.append(f"ℓ = {lstr(l)}: φ0 = {', '.join(fmt_g(x) for x in sorted(s))}"
                         + (f" (paper {', '.join(f'{x:g}' for x in pp)})" if pp else " (not in the paper's Table 1)"))
        L.append("* **φ0**: " + "; ".join(items) + ". Below the paper's near-jamming values where our prepare "
                 "minimiser converges in seconds (the choice of examples/sweeps/reduced.toml); Table 1's compaction depends on φ0.")
        ts = sorted({r.t_settle for r in rs if isnum(r.t_settle)})
        tc = sorted({r.t_collapse for r in rs if isnum(r.t_collapse)})
        rest = sum(bool(r.stage("settle", "at_rest", False)) for r in rs if r.settle_done)
        crest = sum(bool(r.stage("collapse", "at_rest", False)) for r in rs if r.done)
        ncol = sum(r.done for r in rs)
        lmax = max((x for x in (late_rise(r) for r in rs if r.done) if isnum(x)), default=math.nan)
        nset = sum(r.settle_done for r in rs)
        L.append(f"* **t_max**: settling {', '.join(fmt_g(t, 5) for t in ts)} τ, collapse {', '.join(fmt_g(t, 5) for t in tc)} τ "
                 f"(or until at rest) in the sweep; the paper follows collapses to t = {PAPER_T_LATE:g}. "
                 f"{rest} of {nset} settled sweep columns met the strict rest criterion before t_max "
                 "(summary.json `at_rest`); the others end with their weight on the floor (Table 1's last column, at μ = 0.1) "
                 f"but still creeping. {crest} of {ncol} collapses came to rest before t_max; over the last "
                 f"{LATE_FRACTION * 100:.0f}% of the collapse f still rose by up to {fmt(lmax, 3)} (Fig. 4), so some "
                 "final f are lower bounds.")
        Ls = sorted({r.l for r in sweep["runs"] if isnum(r.l)})
        miss = [l for l in PAPER_LENGTHS_SETTLED if not any(same(l, x) for x in Ls)]
        unfinished = [l for l in Ls if not any(r.done for r in sweep["runs"] if same(r.l, l))]
        L.append(f"* **Lengths**: ℓ = {', '.join(lstr(l) for l in Ls)} in the sweep" + (
            f"; ℓ = {', '.join(str(m) for m in miss)} is absent (the paper's Fig. 4 has more lengths between 0.1 and 40)"
            if miss else "") + (f"; no run of ℓ = {', '.join(lstr(l) for l in unfinished)} had finished"
                                if unfinished else "") + ".")
        c0 = rs[0].summary.get("config", {})
        cc, fl = c0.get("contact", {}), c0.get("floor", {})
        L.append(f"* **Not given in the paper, our choice** (docs/model.md): g = {fmt_g(rs[0].g)} k_n d/m, dt = "
                 f"{fmt_g(rs[0].dt)} τ, rod–rod damping c_n = {fmt_g(cc.get('cn'))}, c_t = {fmt_g(cc.get('ct'))}. "
                 f"Given in the paper (ours / paper): k_t = {fmt_g(cc.get('kt'))} / {fmt_g(PAPER_KT)} k_n, γ = "
                 f"{fmt_g(cc.get('gamma'))} / {fmt_g(PAPER_GAMMA)}, floor μ_W = {fmt_g(fl.get('mu'))} / {fmt_g(PAPER_MU_W)}, "
                 f"floor c_n = {fmt_g(fl.get('cn'))} / {fmt_g(PAPER_FLOOR_C)}, floor c_t = {fmt_g(fl.get('ct'))} / "
                 f"{fmt_g(PAPER_FLOOR_C)}" + (" — the same." if all(same(a, b) for a, b in (
                     (cc.get('kt'), PAPER_KT), (cc.get('gamma'), PAPER_GAMMA), (fl.get('mu'), PAPER_MU_W),
                     (fl.get('cn'), PAPER_FLOOR_C), (fl.get('ct'), PAPER_FLOOR_C))) else " — not all the same."))
        mus = sorted({r.mu for r in rs})
        seeds = sorted({r.seed for r in rs if r.seed is not None})
        L.append(f"* **μ grid and statistics**: μ = {', '.join(lstr(m) for m in mus)} with {len(seeds)} seed(s) at one φ0 per ℓ; "
                 "the paper averages over more φ0 and seeds and has a finer μ grid near μ_c, so our μ_c comes from a "
                 "coarse interpolation.")
    else:
        L.append("* The sweep is not available yet; the sizes cannot be compared.")
    if central:
        L.append(f"* **Figs. 11–12** use the single runs of ℓ = {lstr(ctx.collapse_l)} at μ = "
                 f"{', '.join(lstr(r.mu) for r in collapse_sources(ctx, central))} (docs/results.md), not the paper's "
                 f"μ = {', '.join(f'{x:g}' for x in PAPER_FIG11_MU)} next to μ_c.")
    L.append("* **Figs. 6, 7, 9** pool the settled states of the sweep's seeds at μ = "
             f"{lstr(ctx.profile_mu)} and one φ0 per ℓ; the paper pools several φ0.")
    L.append("* Not reproduced here: Figs. 1, 8 (sketches), Figs. 2, 3 (snapshots: `rodpile analyze` renders them, "
             "docs/analysis.md) and Fig. 10 (strain side view of ℓ = 10 at t = 300).")
    L.append("")
    return L


# ------------------------------------------------------------------------------------------------


def main():
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--root", default=here, help="repository root (paths in the report are relative to it)")
    ap.add_argument("--sweep", default=os.path.join(here, "runs", "sweep-reduced"))
    ap.add_argument("--central", default=os.path.join(here, "runs", "central"))
    ap.add_argument("--work", default=os.path.join(here, "runs", "reproduction"), help="analysis outputs (cache)")
    ap.add_argument("--out", default=os.path.join(here, "docs", "reproduction-reduced.md"))
    ap.add_argument("--img", default=None, help="image directory (default: img/reproduction next to --out)")
    ap.add_argument("--rodpile", default=os.environ.get("RODPILE", os.path.join(here, "build", "rodpile")))
    ap.add_argument("--profile-mu", type=float, default=0.1, help="μ of the settled states of Table 1, Figs. 6, 7, 9")
    ap.add_argument("--collapse-l", type=float, default=40.0, help="ℓ of the single runs for Figs. 11, 12")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    if a.img is None:
        a.img = os.path.join(os.path.dirname(os.path.abspath(a.out)), "img", "reproduction")
    ctx = Ctx(a)
    if not os.access(ctx.exe, os.X_OK):
        sys.exit(f"reproduction: no rodpile executable at {ctx.exe} (set --rodpile or RODPILE)")
    os.makedirs(ctx.work, exist_ok=True)
    os.makedirs(ctx.img, exist_ok=True)
    for f in os.listdir(ctx.img):  # figures of sources that disappeared must not linger
        if f.endswith(".png"):
            os.remove(os.path.join(ctx.img, f))

    sweep = load_sweep(ctx)
    central = load_central(ctx)
    agg = aggregate(ctx, sweep) if sweep else None
    prof = profiles(ctx, sweep)
    cen_an = {r.id: analyze_central(ctx, r) for r in collapse_sources(ctx, central)}
    used = [r for r in central if (same(r.mu, ctx.profile_mu) and r.settle_done) or (same(r.l, ctx.collapse_l) and r.done)]

    body = []
    body += section_table1(ctx, sweep, central)
    body += section_fig4(ctx, sweep, agg)
    body += section_fig5(ctx, sweep, agg)
    body += section_fig6(ctx, prof, sweep)
    body += section_fig7(ctx, prof, sweep)
    body += section_fig9(ctx, prof, sweep)
    body += section_fig11(ctx, central, cen_an)
    body += section_fig12(ctx, central, cen_an)

    L = ["# Reproduction report: *Collapse of columns of granular rods*, at reduced size", "",
         "Generated by `bash scripts/reproduction.sh` (`scripts/reproduction.py`) from the run files; do not edit by "
         "hand. Every number about our runs is computed by the script from the runs' summary.json, sweep.json, "
         "collapse_nout.csv and the outputs of `rodpile analyze` and `rodpile sweep --aggregate` (written under "
         f"`{ctx.rel(ctx.work)}`). The paper's numbers are constants in the script, each with the place in the paper "
         "it comes from. Figures are drawn by scripts/plots/figures.py, the drawing the figure scripts of `rodpile analyze` share; each names the paper figure it corresponds to.", ""]
    L += section_status(ctx, sweep, central, prof)
    L += section_sizes(ctx, sweep, used)
    L += body
    L += section_differences(ctx, sweep, used, prof)
    L += section_walltimes(ctx, sweep, used, prof, cen_an)
    L += section_commands(ctx, sweep)
    os.makedirs(os.path.dirname(ctx.out), exist_ok=True)
    tmp = ctx.out + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(L).rstrip() + "\n")
    os.replace(tmp, ctx.out)
    print(f"wrote {ctx.rel(ctx.out)} and {len([f for f in os.listdir(ctx.img) if f.endswith('.png')])} figure(s) in "
          f"{ctx.rel(ctx.img)}")


if __name__ == "__main__":
    main()
