#!/usr/bin/python3
"""Issue 26, item 3: the sensitivity of the paper's headline numbers to its unstated parameters.

Each variant is a sweep file examples/sweeps/calibration_<variant>.toml (baseline, c0.1, c2, mass,
g): l = 40 at mu = 0.04, 0.06, 0.08, 0.1 and l = 20 at mu = 0.1, 0.4, three seeds, a = 1, N = 6144.
Run directories live outside the work tree (the sweep files' out = /work/runs/calibration/...);
only the small results are committed, under results/calibration/<variant>/<point id>/.

  scripts/calibration.py run [VARIANT...]     run (or resume) the sweeps in this order
  [SCREEN_THREADS=1] [SCREEN_JOBS=2] scripts/calibration.py screen [--grid | --all]
                                              first one seed of each variant at l = 40, mu = 0.1,
                                              then the mu_c(40) points (SCREEN below); with
                                              --grid then the three seeds of each variant at
                                              l = 40, mu = 0.1 and 0.04 (GRID); with --all
                                              every point the table still lacks (ALL)
  scripts/calibration.py harvest              copy finished points into results/calibration/ (a
                                              point that blew up too: failure.txt, not run again)
  scripts/calibration.py backfill [VARIANT...] overlaps.json (largest overlap per stage) for points
                                              harvested before it, from their run directories
  scripts/calibration.py table                results/calibration/table.md from results/ alone

A number counts as changed against the baseline only beyond twice its combined standard error,
2 sqrt(se_a^2 + se_b^2), the standard error being s/sqrt(n) over the seeds.
"""
import concurrent.futures
import csv
import glob
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import threading

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import slip_table  # noqa: E402  (the frame analysis both slip scripts share)
from run_layer import f_at, stages, sweep_aggregate, write_overlaps  # noqa: E402  (summary.json by the code base's one rule)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VARIANTS = ["baseline", "c0.1", "c2", "mass", "g"]
RESULTS = os.path.join(ROOT, "results", "calibration")
RODPILE = os.environ.get("RODPILE", os.path.join(ROOT, "build", "rodpile"))
KEEP = ["summary.json", "collapse_nout.csv", "config.toml"]
THREADS = os.environ.get("SCREEN_THREADS", "")  # e.g. 1, to leave a core free for other work
T_SLIP = 1000.0  # the paper's Fig. 12 moment [tau after the walls go], scaled by sqrt(1e-3/g)


def sweep_file(v):
    return os.path.join(ROOT, "examples", "sweeps", f"calibration_{v}.toml")


def sweep_out(v):
    with open(sweep_file(v)) as fh:
        for line in fh:
            if line.startswith("out ="):
                return line.split("=", 1)[1].split("#")[0].strip().strip('"')
    raise SystemExit(f"{sweep_file(v)}: no out = line")


def cmd_run(names):
    for v in names or VARIANTS:
        print(f"== calibration {v}", flush=True)
        subprocess.run([RODPILE, "sweep", sweep_file(v), "--progress", "plain"], check=False)
        cmd_harvest([v])


# The screening order: one seed of every variant at the creeping point first (l = 40, mu = 0.1),
# then the points that bracket mu_c(40). (variant, point id prefix, seed)
SCREEN = [(v, "l40_mu0.1_phi0.1_", 1) for v in ["g", "c2", "mass", "c0.1"]] + [
    ("baseline", "l40_mu0.06_phi0.1_", 1), ("baseline", "l40_mu0.08_phi0.1_", 1),
    ("g", "l40_mu0.04_phi0.1_", 1), ("c2", "l40_mu0.04_phi0.1_", 1), ("mass", "l40_mu0.04_phi0.1_", 1)]


# Then the seeds that decide (a change counts only beyond twice the combined standard error, which
# needs three seeds a point): every variant at l = 40, mu = 0.1 and 0.04, the strongest effects first.
GRID = [(v, f"l40_mu{mu}_phi0.1_", seed) for v in ["mass", "c2", "g", "c0.1"] for mu in ("0.1", "0.04")
        for seed in (1, 2, 3)]

# Then (with --all) everything the table still lacks, in the order that fills its empty cells first:
# the g seeds already begun, the baseline at l = 20, the light damping's seeds, the mass's last seed
# at mu = 0.04, g at mu = 0.04, the baseline's mu_c(40) bracket seeds (short runs that give the
# bracket its uncertainty), then the variants at l = 20, the strongest effects first.
ALL = ([("g", "l40_mu0.1_phi0.1_", s) for s in (2, 3)]
       + [("baseline", f"l20_mu{mu}_phi0.24_", s) for mu in ("0.1", "0.4") for s in (1, 2, 3)]
       + [("c0.1", f"l40_mu{mu}_phi0.1_", s) for mu in ("0.1", "0.04") for s in (1, 2, 3)]
       + [("mass", "l40_mu0.04_phi0.1_", 2)]
       + [("g", "l40_mu0.04_phi0.1_", s) for s in (2, 3)]
       + [("baseline", f"l40_mu{mu}_phi0.1_", s) for mu in ("0.06", "0.08") for s in (2, 3)]
       + [(v, f"l20_mu{mu}_phi0.24_", s) for v in ["mass", "g", "c2", "c0.1"] for mu in ("0.1", "0.4")
          for s in (1, 2, 3)])

_harvest_lock = threading.Lock()


def _point_line(v, prefix, seed):
    with open(os.path.join(sweep_out(v), "jobs.txt")) as fh:
        lines = [l for l in fh if f"/runs/{prefix}" in l and l.split("'")[1].endswith(f"_seed{seed}")]
    return lines[0] if len(lines) == 1 else None


def _run_point(item):
    v, prefix, seed = item
    line = _point_line(v, prefix, seed)
    if line is None:
        print(f"screen: {v} {prefix}seed{seed}: no single matching point, skipped", flush=True)
        return
    point = os.path.basename(line.split("'")[1])
    if os.path.exists(os.path.join(RESULTS, v, point, "summary.json")):
        print(f"screen: {v}/{point} is committed, skipped", flush=True)
        return
    print(f"== screen {v} {prefix}seed{seed}", flush=True)
    if THREADS:  # results are bitwise independent of the thread count
        line = line.replace("--threads 2", f"--threads {THREADS}")
    subprocess.run(["bash", "-c", line], check=False, env=dict(os.environ, RODPILE=RODPILE))
    with _harvest_lock:
        cmd_harvest([v])


def cmd_screen(args):
    """Run (or resume) the SCREEN points (with --grid, then the GRID seeds) through each sweep's
    GNU parallel export (the same run directories as `run`, so a later `run` skips them),
    SCREEN_JOBS at a time (default 1), harvesting each as it ends."""
    order = ALL if "--all" in args else SCREEN + (GRID if "--grid" in args else [])
    for v in dict.fromkeys(v for v, _, _ in order):  # the job lists, once per variant
        subprocess.run([RODPILE, "sweep", sweep_file(v), "--export", "parallel"], check=True,
                       stdout=subprocess.DEVNULL)
    with concurrent.futures.ThreadPoolExecutor(max(1, int(os.environ.get("SCREEN_JOBS", "1")))) as ex:
        list(ex.map(_run_point, order))


def time_scale(cfg_toml):
    g = 1e-3
    section = ""
    for line in cfg_toml.splitlines():
        s = line.strip()
        if s.startswith("["):
            section = s
        elif section == "[gravity]" and s.startswith("g ="):
            g = float(s.split("=", 1)[1].split("#")[0])
    return math.sqrt(1e-3 / g)


def slip_at(run_dir, t_target):
    """Slip statistics of the contact frame nearest t_target after the walls go (None if absent)."""
    if not os.path.exists(os.path.join(run_dir, "collapse_nout.csv")):
        return None
    t0 = slip_table.stage_t0(run_dir)
    best = None
    for fr in glob.glob(os.path.join(run_dir, "traj", "frame.*.dump")):
        with open(fr) as fh:
            fh.readline()
            t = float(fh.readline())
        if abs(t - t0 - t_target) < 1.0 and (best is None or abs(t - t0 - t_target) < best[0]):
            best = (abs(t - t0 - t_target), fr, t - t0)
    if best is None:
        return None
    summary, prof = slip_table.analyze_frame(RODPILE, best[1], 1e-3)
    sc = summary["scalars"]
    keys = ["sliding_fraction", "spring_cap_fraction", "slipping_fraction", "strong_sliding_fraction",
            "strong_slipping_fraction", "slip_q90", "slip_threshold", "slip_window", "contacts_rod_rod"]
    out = {k: slip_table.scalar(sc, k) for k in keys if k in sc}
    out["stage_time"] = best[2]
    return out, prof


def cmd_harvest(names):
    for v in names or VARIANTS:
        runs = os.path.join(sweep_out(v), "runs")
        for d in sorted(glob.glob(os.path.join(runs, "*"))):
            sj = os.path.join(d, "summary.json")
            if not os.path.exists(sj):
                continue
            with open(sj) as fh:
                s = json.load(fh)
            failure = blow_up(d) if s.get("status") == "failed" else None
            if s.get("status") != "done" and failure is None:
                continue
            dest = os.path.join(RESULTS, v, os.path.basename(d))
            if os.path.exists(os.path.join(dest, "summary.json")):
                continue
            os.makedirs(dest, exist_ok=True)
            write_overlaps(d, dest)
            if failure is not None:  # a point that blew up is a result too (and is not run again)
                with open(os.path.join(dest, "failure.txt"), "w") as fh:
                    fh.write(failure + "\n")
                for f in ("config.toml", "summary.json"):
                    shutil.copy2(os.path.join(d, f), os.path.join(dest, f))
                print(f"harvested {v}/{os.path.basename(d)} (blew up)", flush=True)
                continue
            with open(os.path.join(d, "config.toml")) as fh:
                scale = time_scale(fh.read())
            got = slip_at(d, T_SLIP * scale)
            if got:
                with open(os.path.join(dest, "slip_t1000.json"), "w") as fh:
                    json.dump(got[0], fh, indent=2)
                with open(os.path.join(dest, "sliding_z_t1000.csv"), "w") as fh:
                    fh.write(got[1])
            for f in KEEP[::-1]:  # summary.json last: its presence marks a complete harvest
                if os.path.exists(os.path.join(d, f)):
                    shutil.copy2(os.path.join(d, f), os.path.join(dest, f))
            print(f"harvested {v}/{os.path.basename(d)}", flush=True)


def blow_up(run_dir):
    """The blow-up message of a run that stopped on one (log.txt's last such error), else None."""
    try:
        with open(os.path.join(run_dir, "log.txt")) as fh:
            errs = [l.strip() for l in fh if l.startswith("error: run blew up")]
    except OSError:
        return None
    return errs[-1] if errs else None


def cmd_backfill(args):
    """overlaps.json for results harvested before it existed, from run directories still here."""
    for v in args or VARIANTS:
        for dest in sorted(glob.glob(os.path.join(RESULTS, v, "*"))):
            run_dir = os.path.join(sweep_out(v), "runs", os.path.basename(dest))
            if os.path.isdir(dest) and not os.path.exists(os.path.join(dest, "overlaps.json")):
                write_overlaps(run_dir, dest)


def mean_se(xs):
    xs = [x for x in xs if x is not None and not math.isnan(x)]
    if not xs:
        return None
    m = sum(xs) / len(xs)
    if len(xs) < 2:
        return m, float("nan"), len(xs)
    s = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))
    return m, s / math.sqrt(len(xs)), len(xs)


def load_points():
    pts = {}
    for sj in glob.glob(os.path.join(RESULTS, "*", "*", "summary.json")):
        d = os.path.dirname(sj)
        v = os.path.basename(os.path.dirname(d))
        with open(sj) as fh:
            s = json.load(fh)
        cfg = s["config"]
        l, mu = cfg["system"]["length"], cfg["contact"]["mu"]
        scale = math.sqrt(1e-3 / cfg["gravity"]["g"])
        st = stages(s)
        ov = {}
        if os.path.exists(os.path.join(d, "overlaps.json")):
            with open(os.path.join(d, "overlaps.json")) as fh:
                ov = json.load(fh)
        if os.path.exists(os.path.join(d, "failure.txt")):
            with open(os.path.join(d, "failure.txt")) as fh:
                why = fh.read().strip()
            pts.setdefault((v, l, mu), []).append(dict(
                variant=v, l=l, mu=mu, seed=cfg["run"]["seed"], git=s.get("git"), failed=why,
                settle_overlap=ov.get("settle"), **{k: None for k in (
                    "compaction", "settle_stop", "settle_time", "f1000", "f_end", "runout", "slipping", "at_cap")}))
            continue
        rows = []
        with open(os.path.join(d, "collapse_nout.csv")) as fh:
            rows = [(float(r["stage_time"]), float(r["f"])) for r in csv.DictReader(fh)]
        slip = None
        if os.path.exists(os.path.join(d, "slip_t1000.json")):
            with open(os.path.join(d, "slip_t1000.json")) as fh:
                slip = json.load(fh)
        p = dict(variant=v, l=l, mu=mu, seed=cfg["run"]["seed"], git=s.get("git"),
                 compaction=st.get("settle", {}).get("compaction"), settle_stop=st.get("settle", {}).get("stop"),
                 settle_time=st.get("settle", {}).get("end_time"), f1000=f_at(rows, 1000 * scale),
                 f_end=rows[-1][1] if rows else None, runout=st.get("collapse", {}).get("runout"),
                 slipping=slip.get("slipping_fraction") if slip else None,
                 at_cap=slip.get("sliding_fraction") if slip else None, failed=None,
                 settle_overlap=ov.get("settle"))
        pts.setdefault((v, l, mu), []).append(p)
    return pts


def fmt(ms, digits=3):
    if ms is None:
        return "–"
    m, se, n = ms
    return f"{m:.{digits}f} ± {se:.{digits}f} ({n})" if not math.isnan(se) else f"{m:.{digits}f} (1)"


def aggregate_mu_c(variant):
    """mu_c(l) rows (mu_c.csv) of `rodpile sweep --aggregate` over this variant's committed points
    (run_layer.sweep_aggregate): one mu_c rule for the whole code base."""
    dirs = [os.path.dirname(sj) for sj in glob.glob(os.path.join(RESULTS, variant, "*", "summary.json"))]
    if not dirs:
        return []
    tmp = tempfile.mkdtemp(prefix="rodpile_cal_")
    try:
        agg = sweep_aggregate(RODPILE, dirs, os.path.join(tmp, "aggregate"))
        with open(os.path.join(agg, "mu_c.csv")) as fh:
            return list(csv.DictReader(fh))
    except RuntimeError as e:
        raise SystemExit(f"calibration: rodpile sweep --aggregate failed for {variant}: {e}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def cmd_table():
    pts = load_points()
    # (title, l, mu, key, the paper's statement: its place in the paper; a = 3 there, a = 1 here)
    quantities = [("compaction, l = 40, mu = 0.1 (Table 1)", 40, 0.1, "compaction", "0.26 (Table 1, phi0 = 0.10)"),
                  ("f(t = 1000), l = 40, mu = 0.1", 40, 0.1, "f1000", "stands (Fig. 2)"),
                  ("f(end), l = 40, mu = 0.1", 40, 0.1, "f_end", "< 0.3, 'only a few particles' (Figs. 2, 4)"),
                  ("f(end), l = 40, mu = 0.04", 40, 0.04, "f_end", "> 0.3, collapses completely (Fig. 3)"),
                  ("f(end), l = 20, mu = 0.1", 20, 0.1, "f_end", "> 0.3, collapses (Gravity-settled state)"),
                  ("f(end), l = 20, mu = 0.4", 20, 0.4, "f_end", "< 0.3, stands (Gravity-settled state)"),
                  ("slipping fraction at t = 1000, l = 40, mu = 0.1", 40, 0.1, "slipping",
                   "'a very small fraction' (Fig. 12)"),
                  ("at-cap fraction at t = 1000, l = 40, mu = 0.1", 40, 0.1, "at_cap", "'a very small fraction' (Fig. 12)"),
                  ("run-out [d], l = 40, mu = 0.1", 40, 0.1, "runout", "not stated"),
                  ("largest overlap in the settle [d], l = 40, every mu", 40, None, "settle_overlap",
                   "small against d (a Hookean contact)"),
                  ("largest overlap in the settle [d], l = 20, every mu", 20, None, "settle_overlap",
                   "small against d (a Hookean contact)")]
    variants = [v for v in VARIANTS if any(k[0] == v for k in pts)]
    lines = ["# Calibration of the unstated parameters (issue 26, item 3)", "",
             "Generated by `scripts/calibration.py table` from results/calibration/ alone. Each cell: mean ± "
             "standard error (seeds). **Bold**: changed against the baseline by more than twice the combined "
             "standard error. Times of the g variant are scaled by 2 (t = 2000 there is t = 1000 here). The paper's "
             "statements are for its a = 3 columns (Table 1, Figs. 2, 3, 12; a = 1 for Fig. 4); these runs are a = 1, N = 6144.", ""]
    lines.append("| quantity | the paper | " + " | ".join(variants) + " |")
    lines.append("|---|---|" + "---|" * len(variants))
    for title, l, mu, key, paper in quantities:
        cells = []
        base = None
        for v in variants:
            xs = [p[key] for (vv, ll, mm), ps in pts.items() for p in ps
                  if vv == v and ll == l and (mu is None or abs(mm - mu) < 1e-9)]
            ms = mean_se(xs)
            if v == "baseline":
                base = ms
            cell = fmt(ms)
            blew = sum(1 for (vv, ll, mm), ps in pts.items() for p in ps
                       if vv == v and ll == l and (mu is None or abs(mm - mu) < 1e-9) and p["failed"])
            if blew and key != "settle_overlap":
                cell += f", {blew} blew up"
            if v != "baseline" and ms and base and not math.isnan(ms[1]) and not math.isnan(base[1]):
                if abs(ms[0] - base[0]) > 2 * math.sqrt(ms[1] ** 2 + base[1] ** 2):
                    cell = f"**{cell}**"
            cells.append(cell)
        lines.append(f"| {title} | {paper} | " + " | ".join(cells) + " |")
    lines += ["", "mu_c brackets, from `rodpile sweep --aggregate` over each variant's points (src/sweep/"
              "aggregate.cpp, the rule of the sweep and the paper campaign: mean f(end) over the seeds against "
              "f = 0.3, mu_c by linear interpolation between the bracketing mu, its interval [lo, hi] where "
              "f -+ sem cross 0.3, clipped to the bracket):", ""]
    for v in variants:
        for r in aggregate_mu_c(v):
            l, mc, lo, hi, flag = float(r["l"]), float(r["mu_c"]), float(r["mu_c_lo"]), float(r["mu_c_hi"]), r["flag"]
            fs = sorted((mm, mean_se([p["f_end"] for p in ps])) for (vv, ll, mm), ps in pts.items()
                        if vv == v and ll == l and mean_se([p["f_end"] for p in ps]))
            head = f"- {v}, l = {l:g}: " + ", ".join(f"mu = {m:g}: f = {ms[0]:.3f}" for m, ms in fs) + "; "
            if flag == "ok":
                br = (f"mu_c in ({float(r['mu_left']):g}, {float(r['mu_right']):g}], mu_c = {mc:.4f} "
                      f"[{lo:.4f}, {hi:.4f}] ({r['err_method']})")
                if float(r["mu_right"]) - float(r["mu_left"]) > 0.025:
                    br += " (coarse: a wide bracket)"
                if r["err_method"] == "sem" and lo <= float(r["mu_left"]) + 1e-12:
                    br += f" (f -+ sem reaches 0.3 at mu = {float(r['mu_left']):g}: mu_c may lie at or below it)"
            elif flag == "always_stands":
                br = f"mu_c in (0, {float(r['mu_min']):g}] (every point stands)"
            elif flag == "always_collapses":
                br = f"mu_c above {float(r['mu_max']):g} (every point collapses)"
            else:
                br = f"not bracketed ({flag})"
            lines.append(head + br)
    lines += ["", "Points (variant, l, mu, seed, git, settle stop and end time):", ""]
    for k in sorted(pts):
        for p in sorted(pts[k], key=lambda p: p["seed"]):
            if p["failed"]:
                lines.append(f"- {p['variant']} l = {p['l']:g} mu = {p['mu']:g} seed {p['seed']}: git {p['git']}, "
                             f"BLEW UP: {p['failed'].removeprefix('error: ')}")
                continue
            lines.append(f"- {p['variant']} l = {p['l']:g} mu = {p['mu']:g} seed {p['seed']}: git {p['git']}, "
                         f"settle {p['settle_stop']} at t = {p['settle_time']:.0f}, f(end) = {p['f_end']:.4f}")
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "table.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))


def main():
    if len(sys.argv) < 2 or sys.argv[1] not in ("run", "screen", "harvest", "backfill", "table"):
        print(__doc__)
        return 2
    {"run": cmd_run, "screen": cmd_screen, "harvest": cmd_harvest, "backfill": cmd_backfill,
     "table": lambda a: cmd_table()}[sys.argv[1]](sys.argv[2:])
    return 0


if __name__ == "__main__":
    sys.exit(main())
