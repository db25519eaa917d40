#!/usr/bin/python3
"""The paper at its own size (issue 27): a campaign of long runs that survives interruptions and
moves between machines with nothing but git.

Points (POINTS below, in the order they are run): Table 1 (the eight settling runs, a = 3,
N = 18432), Figs. 2 and 3 (l = 40, a = 3, N = 18432, mu = 0.1 and 0.04, to t = 20000), the
Fig. 4/5 scan (a = 1, N = 6144, l = 0.1, 10, 20, 40, two seeds) and Fig. 11 (l = 40 near mu_c).

Run directories live outside the work tree (--runs, default $PAPER_RUNS or /work/runs/paper);
results/paper/<point>/ (--results) holds only what the report needs, small enough to commit:

  done      summary.json (status done; "engines" lists every build that ran part of it),
            config.toml, collapse_nout.csv, and analysis/ (`rodpile analyze`: CSVs, JSON, plots;
            files over 512 kB gzipped)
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
  scripts/paper_campaign.py report                      results/paper/report.md from results/ alone
        (with the scan's f(mu) and mu_c(l) from rodpile's own sweep aggregation of the done scan
        points, written to results/paper/scan/: f_vs_mu.csv, mu_c.csv, sweep_fig4/5.png)

--points FILE replaces POINTS by a JSON list of {"id", "group", "config", "sets", "cpu_h"} (the
tests use a tiny one); --stop-at-rows N stops each run once its thermo.csv has N rows, as the
deadline would (for tests). RODPILE (environment) is the binary, default build/rodpile.
"""
import argparse
import csv
import glob
import gzip
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from paper_numbers import PAPER_TABLE1  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RODPILE = os.environ.get("RODPILE", os.path.join(REPO, "build", "rodpile"))
GZIP_ABOVE = 512 * 1024  # result files larger than this are committed gzipped [bytes]

# ------------------------------------------------------------------------------------------------
# The points. cpu_h: the expected cost on one core of the 2-core development machine, from the
# runs of this size so far (docs/performance.md: the l = 40, N = 18432 case to t = 20000 took
# 1.17 h on 2 threads at dt = 0.03, 2.6 h at dt = 0.02; an N = 18432 settle 0.4-0.5 CPU-h).

TABLE1 = [("l10", "0.41"), ("l10", "0.42"), ("l20", "0.22"), ("l20", "0.23"), ("l20", "0.24"),
          ("l40", "0.08"), ("l40", "0.09"), ("l40", "0.10")]
# The scan: one phi0 per l (Table 1's densest settled states; l = 0.1 below sphere jamming), the
# paper's mu range with extra points around each crossing of f = 0.3 found so far (l = 40:
# mu_c in (0.04, 0.06], docs/validation.md section 6; l = 20: in (0.1, 0.4)).
SCAN_PHI0 = {0.1: 0.55, 10: 0.42, 20: 0.24, 40: 0.10}
SCAN_MU = {0.1: [0.02, 0.04, 0.06, 0.1, 0.2, 0.4, 0.6, 1.0],
           10: [0.02, 0.04, 0.06, 0.1, 0.2, 0.4, 0.6, 1.0],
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


def default_points():
    pts = []
    for l, phi in TABLE1:
        pts.append(dict(id=f"table1_{l}_phi{phi}", group="table1", config=f"examples/table1_{l}_phi{phi}.toml",
                        sets=[], cpu_h=1.0 if l == "l10" else 0.6))
    pts.append(dict(id="fig2_l40_mu0.1", group="fig23", config="examples/fig2_l40_mu0.1.toml", sets=[], cpu_h=5.0))
    pts.append(dict(id="fig3_l40_mu0.04", group="fig23", config="examples/fig3_l40_mu0.04.toml", sets=[],
                    cpu_h=5.0))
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
                                cpu_h=1.0 * 0.01 / dt))
    for mu in (0.06, 0.07, 0.08):
        pid = f"fig11_l40_mu{mu:g}"
        pts.append(dict(id=pid, group="fig11", config="examples/fig2_l40_mu0.1.toml",
                        sets=[f"run.name=\"{pid}\"", f"contact.mu={mu:g}"], cpu_h=5.0))
    return pts


# ------------------------------------------------------------------------------------------------
# A point's state, from its run directory and its results alone.

def read_json(path):
    try:
        with open(path) as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def state(p, runs, results):
    res, run = os.path.join(results, p["id"]), os.path.join(runs, p["id"])
    s = read_json(os.path.join(res, "summary.json"))
    if s and s.get("status") == "done":
        return "done"
    if os.path.exists(os.path.join(res, "failure.txt")):
        return "failed"
    rs = read_json(os.path.join(run, "summary.json"))
    if rs and rs.get("status") == "done":
        return "finished"  # run complete, not harvested yet
    if os.path.exists(os.path.join(run, "checkpoint.bin")):
        return "local"
    if os.path.exists(os.path.join(res, "resume", "checkpoint.bin.gz")):
        return "parked"
    return "pending"


def cpu_seconds(summary):
    """Wall seconds of the run over every process (summary's run wall time; one thread each)."""
    if not summary:
        return 0.0
    return float(summary.get("wall_s") or sum(st.get("wall_s", 0.0) for st in summary.get("stages", [])))


# ------------------------------------------------------------------------------------------------
# Moving a run between its directory and results/.

RESUME_FILES = ["checkpoint.bin", "config.toml", "config.input.toml", "summary.json", "thermo.csv",
                "collapse_nout.csv", "lift_nout.csv", "log.txt"]


def gz_copy(src, dst):
    with open(src, "rb") as fi, gzip.open(dst, "wb", compresslevel=6) as fo:
        shutil.copyfileobj(fi, fo)


def park(p, runs, results):
    """results/<id>/resume/ from the run directory: replaced whole (written beside, then renamed)."""
    run, res = os.path.join(runs, p["id"]), os.path.join(results, p["id"])
    if not os.path.exists(os.path.join(run, "checkpoint.bin")):
        return False
    tmp, dest = os.path.join(res, "resume.tmp"), os.path.join(res, "resume")
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    names = RESUME_FILES + [os.path.basename(f) for f in sorted(glob.glob(os.path.join(run, "*.dump")))]
    for name in names:
        if os.path.exists(os.path.join(run, name)):
            gz_copy(os.path.join(run, name), os.path.join(tmp, name + ".gz"))
    shutil.rmtree(dest, ignore_errors=True)
    os.rename(tmp, dest)
    return True


def unpark(p, runs, results):
    """The run directory again from results/<id>/resume/ (on this or another machine)."""
    run, src = os.path.join(runs, p["id"]), os.path.join(results, p["id"], "resume")
    os.makedirs(os.path.join(run, "traj"), exist_ok=True)
    for f in sorted(glob.glob(os.path.join(src, "*.gz"))):
        with gzip.open(f, "rb") as fi, open(os.path.join(run, os.path.basename(f)[:-3]), "wb") as fo:
            shutil.copyfileobj(fi, fo)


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
                       stdout=subprocess.DEVNULL)
        dest = os.path.join(res, "analysis")
        shutil.rmtree(dest, ignore_errors=True)
        src = os.path.join(run, "analysis")
        for root, _, files in os.walk(src):
            for name in files:
                f = os.path.join(root, name)
                out = os.path.join(dest, os.path.relpath(f, src))
                os.makedirs(os.path.dirname(out), exist_ok=True)
                if os.path.getsize(f) > GZIP_ABOVE:
                    gz_copy(f, out + ".gz")
                else:
                    shutil.copy2(f, out)
    for name in ("config.toml", "collapse_nout.csv", "lift_nout.csv", "summary.json"):  # summary last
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
        used = cpu_seconds(s) / 3600.0
        if st in ("done", "failed", "finished"):
            done_h += used
        else:
            done_h += used
            left_h += max(0.0, p["cpu_h"] - used)
        eng = ",".join((s or {}).get("engines", [(s or {}).get("git", "")])) if s else ""
        print(f"{p['id']:34s} {p['group']:7s} {st:9s} {used:6.2f}  {eng}")
    print(f"\nCPU-hours: {done_h:.1f} spent, about {left_h:.1f} left (estimates: POINTS' cpu_h)")


def cmd_run(points, a):
    todo = [p for p in points if (not a.group or p["group"] in a.group)
            and state(p, a.runs, a.results) in ("pending", "local", "parked", "finished")]
    deadline = time.time() + a.hours * 3600.0 if a.hours else float("inf")
    running = {}  # id -> (point, Popen)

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
        if st == "parked":
            unpark(p, a.runs, a.results)
            st = "local"
        if st == "local":
            cmd = [RODPILE, "run", "--resume", run]
        else:
            cmd = [RODPILE, "run", os.path.join(REPO, p["config"]), "--out", run]
            for kv in p["sets"]:
                cmd += ["--set", kv]
        cmd += ["--threads", "1", "--progress", "off"]
        os.makedirs(a.runs, exist_ok=True)
        log = open(os.path.join(a.runs, p["id"] + ".out"), "a")
        print(f"== {p['id']}: {'resume' if st == 'local' else 'start'}", flush=True)
        running[p["id"]] = (p, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                                env=dict(os.environ, OMP_WAIT_POLICY="passive")))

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
    if a.park:
        cmd_park(points, a)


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


def stages_of(summary):
    out = {}
    for st in summary.get("stages", []):
        if st.get("status") == "done":
            out[st["name"]] = st  # the last finished entry of its name (the rule of src/run)
    return out


def scan_aggregate(points, results):
    """Figs. 4 and 5 from the done scan points: `rodpile sweep --aggregate` (f(mu) per l over the
    seeds, mu_c(l) where the mean f crosses 0.3, with its interval from f -+ sem: src/sweep/
    aggregate.hpp) over a temporary sweep layout whose runs/ link to results/paper/<point>/; its
    tables and plots are copied to results/paper/scan/. Returns that directory, or None."""
    done = [p for p in points if p["group"] == "scan"
            and (read_json(os.path.join(results, p["id"], "summary.json")) or {}).get("status") == "done"]
    if not done:
        return None
    tmp = tempfile.mkdtemp(prefix="rodpile_scan_")
    try:
        os.makedirs(os.path.join(tmp, "runs"))
        for p in done:
            os.symlink(os.path.abspath(os.path.join(results, p["id"])), os.path.join(tmp, "runs", p["id"]))
        r = subprocess.run([RODPILE, "sweep", "--aggregate", tmp], capture_output=True, text=True)
        if r.returncode != 0:
            print(f"report: the scan's aggregation failed: {r.stderr.strip()}", file=sys.stderr)
            return None
        out = os.path.join(results, "scan")
        shutil.rmtree(out, ignore_errors=True)
        shutil.copytree(os.path.join(tmp, "aggregate"), out)
        return out
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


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
    """results/paper/report.md from results/paper/ alone (the points' committed files)."""
    lines = ["# The paper at its own size: campaign status and results", "",
             "Generated by `scripts/paper_campaign.py report` from results/paper/ alone. A point run by more "
             "than one engine build is flagged (†): compare it with care, or rerun it.", ""]
    lines += ["| point | state | CPU-h | engine | result |", "|---|---|---|---|---|"]
    done_h = left_h = 0.0
    for p in points:
        res = os.path.join(a.results, p["id"])
        s = read_json(os.path.join(res, "summary.json"))
        st = "pending"
        if s and s.get("status") == "done":
            st = "done"
        elif os.path.exists(os.path.join(res, "failure.txt")):
            st = "blew up"
        elif os.path.exists(os.path.join(res, "resume", "checkpoint.bin.gz")):
            st = "parked"
        used = cpu_seconds(s) / 3600.0 if s else 0.0
        done_h += used
        if st in ("pending", "parked"):
            left_h += max(0.0, p["cpu_h"] - used)
        eng = s.get("engines", [s.get("git", "?")]) if s else []
        flag = " †" if len(eng) > 1 else ""
        result = ""
        if st == "done":
            sts = stages_of(s)
            parts = []
            if "settle" in sts:
                parts.append(f"phi_settled = {sts['settle'].get('phi_settled', float('nan')):.4f}, "
                             f"compaction = {sts['settle'].get('compaction', float('nan')):.3f}")
            if "collapse" in sts:
                c = sts["collapse"]
                parts.append(f"f = {c.get('f', float('nan')):.4f} at t = {c.get('end_time', float('nan')):.0f} "
                             f"({c.get('stop', '?')})")
            result = "; ".join(parts)
        lines.append(f"| {p['id']} | {st} | {used:.2f} | {', '.join(eng)}{flag} | {result} |")
    lines += ["", f"CPU-hours spent on committed points: {done_h:.1f}; estimated left: {left_h:.1f}.", ""]
    # Table 1 beside the paper's: the settled packing fraction and the compaction of each point.
    lines += ["## Table 1 (a = 3, N = 18432, mu = 0.1)", "",
              "| l | phi0 | phi_f (paper) | phi_f (ours) | compaction (paper) | compaction (ours) |",
              "|---|---|---|---|---|---|"]
    for l, phi0, phi_f, comp in PAPER_TABLE1:
        s = read_json(os.path.join(a.results, f"table1_l{l}_phi{phi0:.2f}", "summary.json"))
        st = stages_of(s).get("settle", {}) if s and s.get("status") == "done" else {}
        ours_phi = f"{st['phi_settled']:.4f}" if "phi_settled" in st else "–"
        ours_c = f"{st['compaction']:.3f}" if "compaction" in st else "–"
        lines.append(f"| {l} | {phi0:.2f} | {phi_f:.3f} | {ours_phi} | {comp:.3f} | {ours_c} |")
    lines.append("")
    # Figs. 4 and 5: the scan's f(mu) and mu_c(l), aggregated by the engine's own sweep code.
    agg = scan_aggregate(points, a.results)
    if agg:
        lines += ["## Figs. 4 and 5: f(mu) and mu_c(l) (a = 1, N = 6144)", "",
                  "From the done scan points by `rodpile sweep --aggregate` (results/paper/scan/). Each "
                  "collapse ran to rest, to f settled (collapse.f_window) or to t = 20000: the points "
                  "table above says which (its `stop`).", ""]
        lines += csv_table(os.path.join(agg, "f_vs_mu.csv"), ["l", "mu", "n_runs", "f_mean", "f_sem"])
        lines += [""]
        if os.path.exists(os.path.join(agg, "mu_c.csv")):
            lines += csv_table(os.path.join(agg, "mu_c.csv"), ["l", "mu_c", "mu_c_lo", "mu_c_hi", "mu_left",
                                                              "mu_right", "flag"])
            lines += [""]
        for png in ("sweep_fig4.png", "sweep_fig5.png"):
            if os.path.exists(os.path.join(agg, png)):
                lines.append(f"![{png}](scan/{png})")
        lines.append("")
    os.makedirs(a.results, exist_ok=True)
    with open(os.path.join(a.results, "report.md"), "w") as fh:
        fh.write("\n".join(lines))
    print("\n".join(lines))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("command", choices=["plan", "run", "park", "harvest", "report"])
    ap.add_argument("ids", nargs="*", help="harvest: these points only")
    ap.add_argument("--runs", default=os.environ.get("PAPER_RUNS", "/work/runs/paper"))
    ap.add_argument("--results", default=os.path.join(REPO, "results", "paper"))
    ap.add_argument("--points", help="a JSON list of points instead of the built-in campaign")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--hours", type=float, default=0.0, help="stop after this many hours (0: never)")
    ap.add_argument("--group", action="append", help="table1, fig23, scan, fig11 (repeatable)")
    ap.add_argument("--commit", action="store_true", help="git commit each harvested or parked point")
    ap.add_argument("--park", action="store_true", help="run: park the unfinished points at the end")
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
