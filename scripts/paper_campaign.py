#!/usr/bin/python3
"""The paper at its own size (issue 27): a campaign of long runs that survives interruptions and
moves between machines with nothing but git.

Points (default_points() below, in the order they are run): Table 1 (the eight settling runs,
a = 3, N = 18432), Figs. 2 and 3 (l = 40, a = 3, N = 18432, mu = 0.1 and 0.04, to t = 20000),
Fig. 10 (l = 10, mu = 0.1, a = 3, to rest), the Fig. 4/5 scan (a = 1, N = 6144, l = 0.1, 10, 20,
40, two seeds) and Fig. 11 (l = 40 near mu_c, a = 3, to t = 20000).

A point is its config file and its --set overrides; a run directory or parked run started under
another definition (campaign_point.json holds the fingerprint) is stale: `run` moves it aside to
<id>.stale-<n> and starts the point afresh.

Run directories live outside the work tree (--runs, default $PAPER_RUNS or /work/runs/paper);
results/paper/<point>/ (--results) holds only what the report needs, small enough to commit:

  done      summary.json (status done; "engines" lists every build that ran part of it),
            config.toml, collapse_nout.csv, overlaps.json (largest overlap per stage), and
            analysis/ (what the report draws of `rodpile analyze`'s output: keep_analysis below;
            files over 512 kB gzipped, pictures not)
  failed    failure.txt (the blow-up message), summary.json, config.toml
  parked    resume/: the unfinished run's checkpoint, summary, config, logs and stage dumps,
            gzipped, so that any machine can continue it (replaced at each park, never
            accumulated)

  scripts/paper_campaign.py plan                        every point: its state, CPU-hours done
                                                        and estimated left
  scripts/paper_campaign.py run [--jobs N] [--hours H] [--group G]... [--commit] [--park]
        start or continue points in order, N at a time (default 2, one thread each); a point
        with a run directory resumes from its checkpoint, a parked one is first unpacked from
        results/; each finished point is harvested (and committed with --commit). After H hours
        no point starts and the running ones are stopped with SIGTERM (they write a checkpoint);
        with --park they are then parked (and committed with --commit).
  scripts/paper_campaign.py park [--commit]            park every unfinished run directory
  scripts/paper_campaign.py harvest [POINT...]          harvest finished run directories again
  scripts/paper_campaign.py report [--doc]              results/paper/report.md from results/ alone
        (scripts/paper_report.py: every table and figure of the paper beside ours, the figures in
        results/paper/figs/, each redrawn only when its inputs changed; the scan's f(mu) and
        mu_c(l) from rodpile's own sweep aggregation of the done scan points, in
        results/paper/scan/); --doc also writes docs/reproduction.md, followed by the quick
        reduced-size report of docs/reproduction-reduced.md

--points FILE replaces POINTS by a JSON list of {"id", "group", "config", "sets", "cpu_h"} and
optionally "start_from" (another point's id: start from the end of its finished run directory,
branch_start below; docs/campaign.md) (the tests use a tiny one); --stop-at-rows N stops each run once its thermo.csv has N rows, as the
deadline would (for tests). RODPILE (environment) is the binary, default build/rodpile.
"""
import argparse
import csv
import glob
import gzip
import hashlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from run_layer import stages, sweep_aggregate, write_overlaps  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RODPILE = os.environ.get("RODPILE", os.path.join(REPO, "build", "rodpile"))
GZIP_ABOVE = 512 * 1024  # result files larger than this are committed gzipped [bytes]
# analyze finds its plot scripts beside a build tree; a binary copied elsewhere (as the campaign's
# is, so that a rebuild cannot replace it under a running point) is told where they are.
ANALYZE_ENV = dict(os.environ, RODPILE_SCRIPTS=os.environ.get("RODPILE_SCRIPTS", os.path.join(REPO, "scripts", "plots")))

# ------------------------------------------------------------------------------------------------
# The points. cpu_h: the expected cost on one core of the 2-core development machine, from the
# runs of this size so far (docs/performance.md: the l = 40, N = 18432 case to t = 20000 took
# 1.17 h on 2 threads at dt = 0.03, 2.6 h at dt = 0.02; an N = 18432 settle 0.4-0.5 CPU-h).

TABLE1 = [("l10", "0.41"), ("l10", "0.42"), ("l20", "0.22"), ("l20", "0.23"), ("l20", "0.24"),
          ("l40", "0.08"), ("l40", "0.09"), ("l40", "0.10")]
# The scan: one phi0 per l (Table 1's densest settled states; l = 0.1 below sphere jamming), the
# paper's mu range with extra points around each crossing of f = 0.3 found so far (l = 40:
# mu_c in (0.04, 0.06], docs/validation.md section 6; l = 20: in (0.1, 0.4); l = 10: 0.7 and 0.8
# added once the scan put its crossing between 0.6 (f = 0.33) and 1 (f = 0.07)).
SCAN_PHI0 = {0.1: 0.55, 10: 0.42, 20: 0.24, 40: 0.10}
SCAN_MU = {0.1: [0.02, 0.04, 0.06, 0.1, 0.2, 0.4, 0.6, 1.0],
           10: [0.02, 0.04, 0.06, 0.1, 0.2, 0.4, 0.6, 0.7, 0.8, 1.0],
           20: [0.02, 0.04, 0.06, 0.1, 0.15, 0.2, 0.3, 0.4, 0.6, 1.0],
           40: [0.02, 0.04, 0.05, 0.06, 0.07, 0.08, 0.1, 0.2, 0.4, 0.6, 1.0]}


# Each scan settle ends at rest or at the creep plateau (as the calibration's, docs/validation.md
# section 6), each collapse at rest, once f has stopped changing (f(kW) - f((k-1)W) <= 0.002 with
# W = 2000 tau, k >= 2: 12 rods of 6144 over 2000 tau, a quarter of the l = 40, mu = 0.1 column's
# creep at t = 1000-2000; docs/config.md, collapse.f_window) or at t = 20000, the paper's longest.
SCAN_F_WINDOW = 2000.0
SCAN_F_CHANGE = 0.002


def scan_dt(l, mu):
    """The scan's time step: 0.02 where a whole-workflow check covers (l, mu) (docs/timestep.md,
    "The scan's corners": l <= 20 at every mu, l = 40 at mu <= 0.1), else the default 0.01."""
    return 0.02 if l <= 20 or mu <= 0.1 else 0.01


# One core, no other load (2026-12-24): l10 phi0.41 1.14 h (settle to t = 8000); l20 phi0.24 and
# l40 phi0.10 settle to rest at t = 7828 and 9785, about 220-250 steps/s (1.0-1.1 h); l10 phi0.42's
# prepare (above our phi_J) compresses for about an hour first.
TABLE1_CPU_H = {("l10", "0.41"): 1.2, ("l10", "0.42"): 2.5, ("l20", "0.22"): 1.2, ("l20", "0.23"): 1.2,
                ("l20", "0.24"): 1.2, ("l40", "0.08"): 1.3, ("l40", "0.09"): 1.3, ("l40", "0.10"): 1.3}


# Measured (2026-12-24, beside one N = 18432 run): scan_l0.1_mu0.02_seed1, settle 74 s, collapse
# 469 s (f settled at t = 14000 after the walls went); the 16 l = 0.1 points took 4-10 min each.
# l = 40 at dt = 0.02 (mu = 0.05, both seeds): 8-8.5 min (settle 2-3 min, collapse 6 min to f
# settled at t = 8000). l = 10 and 20 are not measured yet: 0.2 h at dt = 0.02, twice at 0.01.
SCAN_L01_CPU_H = 0.2
SCAN_CPU_H_DT002 = 0.2


def default_points():
    pts = []
    for l, phi in TABLE1:
        pts.append(dict(id=f"table1_{l}_phi{phi}", group="table1", config=f"examples/table1_{l}_phi{phi}.toml",
                        sets=[], cpu_h=TABLE1_CPU_H[(l, phi)]))
    # Measured (2026-12-24, two at a time on the two cores): fig2 1.14 h, fig3 1.12 h (settle 15-17 min
    # to t = 4800-6054, collapse 51-52 min to t = 20000 at dt = 0.02, about 330 steps/s).
    pts.append(dict(id="fig2_l40_mu0.1", group="fig23", config="examples/fig2_l40_mu0.1.toml", sets=[], cpu_h=1.2))
    pts.append(dict(id="fig3_l40_mu0.04", group="fig23", config="examples/fig3_l40_mu0.04.toml", sets=[],
                    cpu_h=1.2))
    # Fig. 10 (l = 10, mu = 0.1: local strain of a sphere-like failure at the base, over by t ~ 1000):
    # to rest, at most t = 20000, at dt = 0.01 (docs/timestep.md: dt = 0.02 lengthens its run-out by 3 %).
    # Its prepare and settle are table1_l10_phi0.42's (the same keys and seed): where that run's
    # directory is here, the point branches from its end (start_from, branch_start below), and only
    # the collapse is left (3.5 h from scratch: that point took 2.4 h). Measured (2026-12-24, beside
    # the scan): 1.1 h to t = 5460 after the walls went, f = 0.845 since t = 2900, one rod creeping.
    pts.append(dict(id="fig10_l10_mu0.1", group="fig10", config="examples/fig10_l10_mu0.1.toml",
                    sets=["collapse.until_rest=true", "output.dump_interval=100"], cpu_h=1.5,
                    start_from="table1_l10_phi0.42"))
    for l, mus in SCAN_MU.items():
        for mu in mus:
            dt = scan_dt(l, mu)
            for seed in (1, 2):
                pid = f"scan_l{l:g}_mu{mu:g}_seed{seed}"
                pts.append(dict(id=pid, group="scan", config="examples/paper_a1/l40_mu0.1.toml",
                                sets=[f"run.name=\"{pid}\"", f"system.length={l:g}", f"system.phi0={SCAN_PHI0[l]:g}",
                                      f"contact.mu={mu:g}", f"run.seed={seed}", f"integration.dt={dt:g}",
                                      "settle.t_max=10000", "settle.plateau_window=200", "collapse.t_max=20000", "collapse.until_rest=true",
                                      f"collapse.f_window={SCAN_F_WINDOW:g}", f"collapse.f_change={SCAN_F_CHANGE:g}",
                                      "output.dump_interval=1000"],
                                cpu_h=SCAN_L01_CPU_H if l < 1 else SCAN_CPU_H_DT002 * 0.02 / dt))
    for mu in (0.06, 0.07, 0.08):
        pid = f"fig11_l40_mu{mu:g}"
        pts.append(dict(id=pid, group="fig11", config="examples/fig2_l40_mu0.1.toml",
                        sets=[f"run.name=\"{pid}\"", f"contact.mu={mu:g}"], cpu_h=1.2))  # as fig2's
    return pts


# ------------------------------------------------------------------------------------------------
# A point's state, from its run directory and its results alone.

def read_json(path):
    try:
        with open(path) as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def fingerprint(p):
    """What defines a point: its config file's bytes and its --set overrides (sha256). A run
    directory or parked run made under another definition is stale: it is not resumed."""
    h = hashlib.sha256()
    with open(os.path.join(REPO, p["config"]), "rb") as fh:
        h.update(fh.read())
    h.update("\0".join(p["sets"]).encode())
    return h.hexdigest()


ENGINES_FILE = "engines.json"  # in results/: builds declared to compute the same (docs/campaign.md)


def engine_classes(results):
    """{hash: class} from results/engines.json, {"equivalent": [{"engines": [hash, ...], "why": ...}]}:
    builds listed together compute bitwise the same (the same src/ and app/; "why" says how that
    was checked), so a run resumed across them is not a run of two engines. A hash not listed is
    its own class."""
    data = read_json(os.path.join(results, ENGINES_FILE)) or {}
    out = {}
    for i, e in enumerate(data.get("equivalent", [])):
        for h in e.get("engines", []):
            out[h] = f"class{i}"
    return out


def distinct_engines(engines, classes):
    """How many different engines ran a point: its builds counted once per equivalence class."""
    return len({classes.get(h, h) for h in engines})


POINT_FILE = "campaign_point.json"  # in the run directory: {"id", "fingerprint", "config", "sets"}


def point_record(p):
    return dict(id=p["id"], fingerprint=fingerprint(p), config=p["config"], sets=p["sets"])


def recorded_fingerprint(run, res):
    """The definition a run directory (or else a parked run) was started under; None if unknown."""
    rec = read_json(os.path.join(run, POINT_FILE))
    if rec is None and os.path.exists(os.path.join(res, "resume", POINT_FILE + ".gz")):
        try:
            with gzip.open(os.path.join(res, "resume", POINT_FILE + ".gz"), "rt") as fh:
                rec = json.load(fh)
        except (OSError, ValueError):
            rec = None
    return (rec or {}).get("fingerprint")


def state(p, runs, results):
    """A point's state from its run directory under `runs` and its results; runs=None: from the
    results alone (what another machine sees): done, failed, stale, parked or pending."""
    res = os.path.join(results, p["id"])
    run = os.path.join(runs, p["id"]) if runs else os.path.join(res, ".no-run-directory")
    s = read_json(os.path.join(res, "summary.json"))
    if s and s.get("status") == "done":
        return "done"
    if os.path.exists(os.path.join(res, "failure.txt")):
        return "failed"
    unfinished = os.path.exists(os.path.join(run, "checkpoint.bin")) or os.path.exists(
        os.path.join(res, "resume", "checkpoint.bin.gz"))
    if unfinished and recorded_fingerprint(run, res) != fingerprint(p):
        return "stale"  # started under another definition of the point (or by hand): start afresh
    rs = read_json(os.path.join(run, "summary.json"))
    if rs and rs.get("status") == "done":
        return "finished"  # run complete, not harvested yet
    if os.path.exists(os.path.join(run, "checkpoint.bin")):
        return "local"
    if os.path.exists(os.path.join(res, "resume", "checkpoint.bin.gz")):
        return "parked"
    return "pending"


def hours(p, st, summary, runs=None, results=None):
    """(CPU-hours spent, CPU-hours estimated left) of a point in state st. An unfinished run's
    summary counts only its finished stages: its time so far is thermo.csv's last wall_s (the
    run directory's, under runs, or the parked copy's, under results)."""
    used = cpu_seconds(summary)
    if st in ("local", "parked") and (runs or results):
        used = max(used, thermo_wall_s(p, st, runs, results))
    used /= 3600.0
    left = 0.0 if st in ("done", "failed", "finished") else max(0.0, p["cpu_h"] - used)
    return used, left


def thermo_wall_s(p, st, runs, results):
    """The last wall_s of a point's thermo.csv (seconds since the run started, over every
    process that ran it): the run directory's when local, resume/thermo.csv.gz when parked."""
    if st == "local" and runs:
        path, opener = os.path.join(runs, p["id"], "thermo.csv"), open
    elif st == "parked" and results:
        path, opener = os.path.join(results, p["id"], "resume", "thermo.csv.gz"), gzip.open
    else:
        return 0.0
    last = 0.0
    try:
        with opener(path, "rt") as fh:
            for r in csv.DictReader(fh):
                try:
                    last = float(r["wall_s"])
                except (KeyError, TypeError, ValueError):
                    continue
    except OSError:
        return 0.0
    return last


def cpu_seconds(summary):
    """Wall seconds of the run over every process (summary's run wall time; one thread each)."""
    if not summary:
        return 0.0
    # A branch's summary lists its parent's finished stages too: their time is the parent's.
    t0 = (summary.get("branch") or {}).get("time", -math.inf)
    return float(summary.get("wall_s") or sum(st.get("wall_s", 0.0) for st in summary.get("stages", [])
                                              if st.get("end_time", math.inf) > t0))


# ------------------------------------------------------------------------------------------------
# Starting a point from the end of another (start_from): a point whose stages up to the parent's
# last are the parent's, with the same keys, computes the same states as the parent did, so it can
# go on from the parent's final checkpoint (`rodpile run --branch`: bitwise the run from scratch,
# tests/cli/test_paper_campaign.sh). Only keys that cannot act before the parent's end may differ.

BRANCH_FREE = ("run.name", "output.", "collapse.")  # keys (prefixes) a branch may change


def set_args(sets):
    """--set options for rodpile, one per key=value override."""
    return [x for kv in sets for x in ("--set", kv)]


def engines_of(summary, missing="?"):
    """The builds that ran a run (summary.json's "engines"; older summaries name only "git")."""
    return summary.get("engines", [summary.get("git", missing)])


def resolved_config(p):
    """A point's config with every default filled in (`rodpile check`), as a flat {key: value}."""
    cmd = [RODPILE, "check", os.path.join(REPO, p["config"])] + set_args(p["sets"])
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"rodpile check {p['config']}: {out.stderr.strip()}")
    return flat_toml(out.stdout)


def flat_toml(text):
    flat = {}

    def walk(prefix, d):
        for k, v in d.items():
            if isinstance(v, dict):
                walk(prefix + k + ".", v)
            else:
                flat[prefix + k] = v
    walk("", tomllib.loads(text))
    return flat


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return repr(v)


def branch_overrides(child, parent_cfg, parent_stages):
    """The --set overrides that turn the parent's resolved config into the child's, or (None, why)
    when the child cannot start from the parent's end: another key differs, or its stages do not
    begin with the parent's."""
    st = child.get("run.stages", [])
    if st[:len(parent_stages)] != parent_stages or len(st) <= len(parent_stages):
        return None, f"run.stages {st} does not extend the parent's {parent_stages}"
    sets = []
    for k in sorted(set(child) | set(parent_cfg)):
        if child.get(k) == parent_cfg.get(k):
            continue
        if k not in child or k not in parent_cfg or not (k == "run.stages" or k.startswith(BRANCH_FREE)):
            return None, f"{k} differs ({parent_cfg.get(k)!r} in the parent, {child.get(k)!r} here)"
        sets.append(f"{k}={toml_value(child[k])}")
    return sets, ""


# Stage dumps of the parent that the child's analysis reads (its settled frame) and its park carries.
PARENT_DUMPS = ("prepare.dump", "settle.dump", "settle.contacts.dump", "minimize.dump")


def branch_start(p, points, runs, results):
    """(command, record, the point's resolved config) that starts p from its start_from parent's
    final checkpoint, or None (with the reason printed) when the parent's finished run directory is
    not here or does not fit."""
    parent = next((q for q in points if q["id"] == p.get("start_from")), None)
    if parent is None:
        parent = next((q for q in default_points() if q["id"] == p.get("start_from")), None)
    if parent is None:
        return None
    prun = os.path.join(runs, parent["id"])
    s = read_json(os.path.join(prun, "summary.json")) or {}
    why, child = "", None
    if s.get("status") != "done" or not os.path.exists(os.path.join(prun, "checkpoint.bin")):
        why = "its run directory holds no finished run"
    elif recorded_fingerprint(prun, os.path.join(results, parent["id"])) != fingerprint(parent):
        why = "its run directory was made under another definition"
    else:
        with open(os.path.join(prun, "config.toml")) as fh:
            pcfg = flat_toml(fh.read())
        child = resolved_config(p)
        sets, why = branch_overrides(child, pcfg, pcfg.get("run.stages", []))
    if why:
        print(f"== {p['id']}: from scratch, not from {parent['id']}'s end: {why}", flush=True)
        return None
    run = os.path.join(runs, p["id"])
    os.makedirs(run, exist_ok=True)
    for name in PARENT_DUMPS:
        if os.path.exists(os.path.join(prun, name)):
            shutil.copy2(os.path.join(prun, name), os.path.join(run, name))
    cmd = [RODPILE, "run", "--branch", os.path.join(prun, "checkpoint.bin"), "--out", run] + set_args(sets)
    return cmd, dict(point=parent["id"], fingerprint=fingerprint(parent), engines=engines_of(s, None),
                     sets=sets), child


def branch_config_ok(child, run, timeout=60.0):
    """Whether the branch's own config.toml (written before its first step) is the point's
    resolved config `child`, key for key; waits for it up to timeout seconds."""
    path = os.path.join(run, "config.toml")
    t0 = time.time()
    while not os.path.exists(path) and time.time() - t0 < timeout:
        time.sleep(0.2)
    try:
        with open(path) as fh:
            return flat_toml(fh.read()) == child
    except (OSError, ValueError):
        return False


# ------------------------------------------------------------------------------------------------
# Moving a run between its directory and results/.

RESUME_FILES = [POINT_FILE, "checkpoint.bin", "config.toml", "config.input.toml", "summary.json", "thermo.csv",
                "collapse_nout.csv", "lift_nout.csv", "log.txt"]


def gz_copy(src, dst):
    with open(src, "rb") as fi, gzip.open(dst, "wb", compresslevel=6) as fo:
        shutil.copyfileobj(fi, fo)


# Left out of a park: the contact dumps of the frictionless stages (no tangential springs, so
# `rodpile analyze` recomputes them exactly from the state; at N = 18432 above jamming 11 MB
# gzipped, twice the checkpoint), which no report section reads.
UNPARKED_DUMPS = ("prepare.contacts.dump", "minimize.contacts.dump")


def dump_time(path):
    """The time [tau] in a dump's header (its first item is TIME), or None."""
    try:
        with open(path) as fh:
            if fh.readline().strip() != "ITEM: TIME":
                return None
            return float(fh.readline())
    except (OSError, ValueError):
        return None


def moment_frames(p, run):
    """The traj/ files (frame and its contacts) nearest each of the point's figure moments
    (MOMENTS, tau after the walls go: the settle's end time) that the run has already passed:
    frames written after a resume cannot replace them, so a park carries them."""
    moments = MOMENTS.get(p["group"], [])
    settle = stages(read_json(os.path.join(run, "summary.json"))).get("settle")
    frames = sorted(glob.glob(os.path.join(run, "traj", "frame.*.dump")))
    if not moments or not settle or not frames:
        return []
    t0 = float(settle["end_time"])
    times = {f: dump_time(f) for f in frames}
    times = {f: t - t0 for f, t in times.items() if t is not None}
    keep = []
    for t in moments:
        if not times or max(times.values()) < t - 1e-6 * max(1.0, t):  # (round-off in the frames' clock)
            continue  # not reached yet: the resumed run writes it
        f = min(times, key=lambda g: (abs(times[g] - t), g))
        c = os.path.join(run, "traj", "contacts." + os.path.basename(f)[len("frame."):])
        keep += [g for g in (f, c) if os.path.exists(g) and g not in keep]
    return keep


def park(p, runs, results):
    """results/<id>/resume/ from the run directory: replaced whole (written beside, then renamed)."""
    run, res = os.path.join(runs, p["id"]), os.path.join(results, p["id"])
    if not os.path.exists(os.path.join(run, "checkpoint.bin")):
        return False
    tmp, dest = os.path.join(res, "resume.tmp"), os.path.join(res, "resume")
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    names = RESUME_FILES + [os.path.basename(f) for f in sorted(glob.glob(os.path.join(run, "*.dump")))
                            if os.path.basename(f) not in UNPARKED_DUMPS]
    for name in names:
        if os.path.exists(os.path.join(run, name)):
            gz_copy(os.path.join(run, name), os.path.join(tmp, name + ".gz"))
    frames = moment_frames(p, run)
    if frames:
        os.makedirs(os.path.join(tmp, "traj"))
    for f in frames:
        gz_copy(f, os.path.join(tmp, "traj", os.path.basename(f) + ".gz"))
    shutil.rmtree(dest, ignore_errors=True)
    os.rename(tmp, dest)
    return True


def set_aside(p, runs, results):
    """A stale run directory is moved to <id>.stale-<n> (kept, not deleted) and a stale parked
    run removed from results/, so that the point starts afresh under its current definition."""
    run = os.path.join(runs, p["id"])
    if os.path.exists(run):
        n = 1
        while os.path.exists(f"{run}.stale-{n}"):
            n += 1
        os.rename(run, f"{run}.stale-{n}")
        print(f"== {p['id']}: its run directory was made under another definition of the point; "
              f"moved to {os.path.basename(run)}.stale-{n}", flush=True)
    shutil.rmtree(os.path.join(results, p["id"], "resume"), ignore_errors=True)


def unpark(p, runs, results):
    """The run directory again from results/<id>/resume/ (on this or another machine)."""
    run, src = os.path.join(runs, p["id"]), os.path.join(results, p["id"], "resume")
    os.makedirs(os.path.join(run, "traj"), exist_ok=True)
    for sub in ("", "traj"):  # traj/: the frames at the figure's moments (moment_frames)
        for f in sorted(glob.glob(os.path.join(src, sub, "*.gz"))):
            with gzip.open(f, "rb") as fi, open(os.path.join(run, sub, os.path.basename(f)[:-3]), "wb") as fo:
                shutil.copyfileobj(fi, fo)


# What a point keeps of `rodpile analyze`'s output (small enough to commit): the run's series and
# f(t), the plots and renders, and of the analysed frames only the settled one, the last one and
# those nearest the paper's moments of its figure; per-rod files (com.csv, strain.csv: 1-2 MB at
# N = 18432) only where a figure draws rods.
MOMENTS = {"fig10": [300.0], "fig23": [1000.0], "fig11": [1000.0]}  # [tau after the walls go]
PER_ROD = {"fig10": ("com.csv", "strain.csv"), "fig23": ("com.csv",), "fig11": ("com.csv",)}
RENDER_AT = {"fig23": [1000.0]}  # Figs. 2 and 3 (B): the intermediate stage, beside (A) and (C)
PER_ROD_FILES = ("com.csv", "strain.csv")
# The scan's 74 points feed Figs. 4 and 5 through the aggregate alone (summary.json, f(t)): their
# pictures (plots and renders, about 2 MB a point) are not kept.
NO_PICTURES = ("scan",)


def analysed_frames(adir):
    """{frame name: (time [tau], state file)} from the analysis's meta.json."""
    m = read_json(os.path.join(adir, "meta.json")) or {}
    frames = (m.get("analyze") or {}).get("frames") or {}
    return {k: (float(v.get("time", float("nan"))), v.get("file")) for k, v in frames.items()}


def nearest(frames, t):
    cands = [(abs(tt - t), k) for k, (tt, _) in frames.items() if k not in ("settled",) and tt == tt]
    return min(cands)[1] if cands else None


def put(src, dst):
    """Copies src to dst, gzipped (dst.gz) above GZIP_ABOVE; pictures stay as they are (already
    compressed, and the report shows them)."""
    os.makedirs(os.path.dirname(dst), exist_ok=True)
    if os.path.getsize(src) > GZIP_ABOVE and not src.endswith(".png"):
        gz_copy(src, dst + ".gz")
    else:
        shutil.copy2(src, dst)


def keep_analysis(p, run, src, dest):
    shutil.rmtree(dest, ignore_errors=True)
    if not os.path.isdir(src):
        return
    frames = analysed_frames(src)
    keep = {"settled", "final"} | {nearest(frames, t) for t in MOMENTS.get(p["group"], [])}
    per_rod = PER_ROD.get(p["group"], ())
    for name in sorted(os.listdir(src)):
        f = os.path.join(src, name)
        if os.path.isfile(f):
            put(f, os.path.join(dest, name))
        elif name in ("plots", "render"):
            if p["group"] in NO_PICTURES:
                continue
            for q in sorted(glob.glob(os.path.join(f, "*"))):
                put(q, os.path.join(dest, name, os.path.basename(q)))
        elif name in keep:
            for q in sorted(glob.glob(os.path.join(f, "*"))):
                if os.path.basename(q) not in PER_ROD_FILES or os.path.basename(q) in per_rod:
                    put(q, os.path.join(dest, name, os.path.basename(q)))
    # Renders at the figure's intermediate moments: the single state analysed alone.
    for t in RENDER_AT.get(p["group"], []):
        k = nearest(frames, t)
        if k == "final":
            continue  # rendered already
        state_file = frames[k][1] if k else None
        if state_file and not os.path.exists(state_file):  # meta.json's path is relative to analyze's cwd
            state_file = os.path.join(run, "traj", os.path.basename(state_file))
        if not state_file or not os.path.exists(state_file):
            continue
        tmp = tempfile.mkdtemp(prefix="rodpile_render_")
        try:
            subprocess.run([RODPILE, "analyze", state_file, "--config", os.path.join(run, "config.toml"),
                            "--out", tmp, "--no-plots", "--progress", "off"], check=False,
                           stdout=subprocess.DEVNULL, env=ANALYZE_ENV)
            for q in sorted(glob.glob(os.path.join(tmp, "render", "*.png"))):
                view = "side" if q.endswith("_side.png") else "oblique"
                put(q, os.path.join(dest, "render", f"{k}_{view}.png"))
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


def harvest(p, runs, results):
    run, res = os.path.join(runs, p["id"]), os.path.join(results, p["id"])
    s = read_json(os.path.join(run, "summary.json"))
    if not s:
        return False
    os.makedirs(res, exist_ok=True)
    if s.get("status") != "done":
        errs = []
        if os.path.exists(os.path.join(run, "log.txt")):
            with open(os.path.join(run, "log.txt")) as fh:
                errs = [l.strip() for l in fh if l.startswith("error: run blew up")]
        if not errs:
            return False
        with open(os.path.join(res, "failure.txt"), "w") as fh:
            fh.write(errs[-1] + "\n")
    else:
        subprocess.run([RODPILE, "analyze", run, "--no-movie", "--progress", "off"], check=False,
                       stdout=subprocess.DEVNULL, env=ANALYZE_ENV)
        keep_analysis(p, run, os.path.join(run, "analysis"), os.path.join(res, "analysis"))
    write_overlaps(run, res)  # the largest overlap of each stage (the settle's impact), from thermo.csv
    for name in (POINT_FILE, "config.toml", "collapse_nout.csv", "lift_nout.csv", "summary.json"):  # summary last
        if os.path.exists(os.path.join(run, name)):
            shutil.copy2(os.path.join(run, name), os.path.join(res, name))
    shutil.rmtree(os.path.join(res, "resume"), ignore_errors=True)
    return True


def commit(paths, message):
    subprocess.run(["git", "-C", REPO, "add", "-A", "--"] + paths, check=False)
    if subprocess.run(["git", "-C", REPO, "diff", "--cached", "--quiet"]).returncode != 0:
        subprocess.run(["git", "-C", REPO, "commit", "-q", "-m", message], check=False)


# ------------------------------------------------------------------------------------------------
# Commands.

def cmd_plan(points, a):
    done_h = left_h = 0.0
    print(f"{'point':34s} {'group':7s} {'state':9s} {'CPU-h':>6s}  engines")
    for p in points:
        st = state(p, a.runs, a.results)
        s = read_json(os.path.join(a.results, p["id"], "summary.json")) or read_json(
            os.path.join(a.runs, p["id"], "summary.json"))
        used, left = hours(p, st, s, a.runs, a.results)
        done_h += used
        left_h += left
        eng = ",".join(engines_of(s, "")) if s else ""
        print(f"{p['id']:34s} {p['group']:7s} {st:9s} {used:6.2f}  {eng}")
    print(f"\nCPU-hours: {done_h:.1f} spent, about {left_h:.1f} left (estimates: POINTS' cpu_h)")


def cmd_run(points, a):
    todo = [p for p in points if (not a.group or p["group"] in a.group)
            and state(p, a.runs, a.results) in ("pending", "local", "parked", "finished", "stale")]
    deadline = time.time() + a.hours * 3600.0 if a.hours else float("inf")
    running = {}  # id -> (point, Popen)
    ran = set()  # the points this run started or resumed: the only ones its --park may park

    def finish(p, rc):
        if rc == 0 and harvest(p, a.runs, a.results):
            print(f"== {p['id']}: done, harvested", flush=True)
            if a.commit:
                commit([os.path.join(a.results, p["id"])], f"results/paper: {p['id']}")
        elif rc == 3 and harvest(p, a.runs, a.results):
            print(f"== {p['id']}: blew up (results/.../failure.txt)", flush=True)
            if a.commit:
                commit([os.path.join(a.results, p["id"])], f"results/paper: {p['id']} blew up")
        else:
            print(f"== {p['id']}: stopped (exit {rc})", flush=True)

    def start(p):
        st = state(p, a.runs, a.results)
        run = os.path.join(a.runs, p["id"])
        if st == "finished":
            finish(p, 0)
            return
        if st == "stale":
            set_aside(p, a.runs, a.results)
            st = "pending"
        if st == "parked":
            unpark(p, a.runs, a.results)
            st = "local"
        os.makedirs(a.runs, exist_ok=True)
        branch = branch_start(p, points, a.runs, a.results) if st == "pending" and p.get("start_from") else None
        if st == "local":
            cmd = [RODPILE, "run", "--resume", run]
        elif branch:
            cmd = branch[0]
        else:
            cmd = [RODPILE, "run", os.path.join(REPO, p["config"]), "--out", run] + set_args(p["sets"])
        cmd += ["--threads", "1", "--progress", "off"]
        if st != "local":
            os.makedirs(run, exist_ok=True)
            rec = dict(point_record(p), **({"branched_from": branch[1]} if branch else {}))
            with open(os.path.join(run, POINT_FILE), "w") as fh:
                json.dump(rec, fh, indent=1)
        log = open(os.path.join(a.runs, p["id"] + ".out"), "a")
        how = "resume" if st == "local" else (f"start from {p['start_from']}'s end" if branch else "start")
        print(f"== {p['id']}: {how}", flush=True)
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                env=dict(os.environ, OMP_WAIT_POLICY="passive"))
        if branch and not branch_config_ok(branch[2], run):
            # Not the point's config after all: stop it, set its directory aside, start afresh.
            proc.send_signal(signal.SIGTERM)
            proc.wait()
            print(f"== {p['id']}: the branch's config is not the point's; from scratch", flush=True)
            set_aside(p, a.runs, a.results)
            p = dict(p, start_from=None)
            start(p)
            return
        running[p["id"]] = (p, proc)
        ran.add(p["id"])

    def rows(p):
        try:
            with open(os.path.join(a.runs, p["id"], "thermo.csv")) as fh:
                return sum(1 for _ in fh)
        except OSError:
            return 0

    stopping = False
    while todo or running:
        while not stopping and todo and len(running) < a.jobs and time.time() < deadline:
            start(todo.pop(0))
        for pid, (p, proc) in list(running.items()):
            if proc.poll() is not None:
                del running[pid]
                finish(p, proc.returncode)
            elif a.stop_at_rows and rows(p) >= a.stop_at_rows:
                proc.send_signal(signal.SIGTERM)
        if time.time() >= deadline and not stopping:
            stopping = True
            print("== the deadline: stopping the running points (they write a checkpoint)", flush=True)
            for _, proc in running.values():
                proc.send_signal(signal.SIGTERM)
        if stopping and not running:
            break
        if a.stop_at_rows and not running and not todo:
            break
        time.sleep(0.2)
    if a.park:  # (not the list's other local points: another process may be running them)
        cmd_park([p for p in points if p["id"] in ran], a)


def cmd_park(points, a):
    for p in points:
        if state(p, a.runs, a.results) == "local" and park(p, a.runs, a.results):
            print(f"== {p['id']}: parked in {os.path.join(a.results, p['id'], 'resume')}", flush=True)
            if a.commit:
                commit([os.path.join(a.results, p["id"])], f"results/paper: {p['id']} parked (unfinished)")


def cmd_harvest(points, a):
    for p in points:
        if a.ids and p["id"] not in a.ids:
            continue
        s = read_json(os.path.join(a.runs, p["id"], "summary.json"))
        if s and (s.get("status") == "done" or s.get("status") == "failed") and harvest(p, a.runs, a.results):
            print(f"harvested {p['id']}")


def scan_aggregate(points, results):
    """Figs. 4 and 5 from the done scan points: `rodpile sweep --aggregate` (f(mu) per l over the
    seeds, mu_c(l) where the mean f crosses 0.3, with its interval from f -+ sem: src/sweep/
    aggregate.hpp, through run_layer.sweep_aggregate) over the done points' results/paper/<point>/;
    its tables and plots go to results/paper/scan/. Returns that directory, or None."""
    done = [p for p in points if p["group"] == "scan"
            and (read_json(os.path.join(results, p["id"], "summary.json")) or {}).get("status") == "done"]
    if not done:
        return None
    try:
        return sweep_aggregate(RODPILE, [os.path.join(results, p["id"]) for p in done], os.path.join(results, "scan"))
    except RuntimeError as e:
        print(f"report: the scan's aggregation failed: {e}", file=sys.stderr)
        return None


def csv_table(path, cols):
    """A markdown table of the columns `cols` of a CSV file (numbers to 4 significant digits)."""
    with open(path) as fh:
        rows = list(csv.DictReader(fh))

    def cell(v):
        try:
            return f"{float(v):.4g}"
        except ValueError:
            return v
    return ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)] + [
        "| " + " | ".join(cell(r.get(c, "")) for c in cols) + " |" for r in rows]


def cmd_report(points, a):
    """results/paper/report.md (and with --doc docs/reproduction.md) from results/paper/ alone."""
    import paper_report  # the report's sections and figures (matplotlib through scripts/plots/)
    print("\n".join(paper_report.report(points, a.results, doc=a.doc)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("command", choices=["plan", "run", "park", "harvest", "report"])
    ap.add_argument("ids", nargs="*", help="harvest: these points only")
    ap.add_argument("--runs", default=os.environ.get("PAPER_RUNS", "/work/runs/paper"))
    ap.add_argument("--results", default=os.path.join(REPO, "results", "paper"))
    ap.add_argument("--points", help="a JSON list of points instead of the built-in campaign")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--hours", type=float, default=0.0, help="stop after this many hours (0: never)")
    ap.add_argument("--group", action="append", help="table1, fig23, fig10, scan, fig11 (repeatable)")
    ap.add_argument("--commit", action="store_true", help="git commit each harvested or parked point")
    ap.add_argument("--park", action="store_true", help="run: park the unfinished points at the end")
    ap.add_argument("--doc", nargs="?", const=os.path.join(REPO, "docs", "reproduction.md"), default=None,
                    help="report: also write docs/reproduction.md (or the path given)")
    ap.add_argument("--stop-at-rows", type=int, default=0, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.points:
        with open(a.points) as fh:
            points = json.load(fh)
        for p in points:
            p.setdefault("sets", [])
            p.setdefault("cpu_h", 0.0)
            p.setdefault("group", "test")
    else:
        points = default_points()
    {"plan": cmd_plan, "run": cmd_run, "park": cmd_park, "harvest": cmd_harvest,
     "report": cmd_report}[a.command](points, a)
    return 0


if __name__ == "__main__":
    sys.exit(main())
