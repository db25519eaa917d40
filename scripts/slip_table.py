#!/usr/bin/env python3
"""Slip and Coulomb-cap statistics of the contact frames of one or more run directories.

For each run directory, every traj/frame.*.dump with its contact dump is analysed by
`rodpile analyze STATE.dump` (the same C++ observables as `rodpile analyze RUN_DIR`), and the
fractions of rod-rod contacts at the cap (flagged), by kind (spring at the cap, damping over
it, opening), slipping (slip over the run's output.slip_window above the threshold) and the
slip quantiles are collected per frame, then averaged over the frames at stage times in
[--t-from, --t-to]. Writes a CSV per frame and a summary JSON; prints a Markdown table.

usage: scripts/slip_table.py RUN_DIR... --out results/creep/NAME [--rodpile build/rodpile]
       [--slip-threshold 1e-3] [--t-from 0] [--t-to 1e30]
"""
import argparse
import csv
import glob
import json
import os
import subprocess
import sys
import tempfile

KEYS = ["contacts_rod_rod", "sliding_fraction", "spring_cap_fraction", "damping_cap_fraction",
        "opening_fraction", "slipping_fraction", "strong_sliding_fraction", "strong_slipping_fraction",
        "slip_mean", "slip_q50", "slip_q90", "slip_q99", "mobilisation_mean"]


def collapse_f(run):
    """f(t) of the run: (first, last) rows of collapse_nout.csv as (stage_time, f)."""
    path = os.path.join(run, "collapse_nout.csv")
    if not os.path.exists(path):
        return None
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return None
    return [(float(r["stage_time"]), float(r["f"])) for r in (rows[0], rows[-1])]


def stage_t0(run):
    """Absolute time at which the collapse stage began (t = 0 of the collapse), or 0."""
    path = os.path.join(run, "collapse_nout.csv")
    if os.path.exists(path):
        with open(path) as fh:
            r = next(csv.DictReader(fh), None)
        if r:
            return float(r["time"]) - float(r["stage_time"])
    return 0.0


def analyze_frame(rodpile, frame, slip_threshold):
    """`rodpile analyze FRAME` in a scratch directory: (summary.json of the frame, sliding_z.csv text).
    The one place the slip scripts (this one, scripts/calibration.py) run the C++ observables."""
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([rodpile, "analyze", frame, "--no-plots", "--no-render", "--no-movie", "--progress", "off",
                        "--slip-threshold", str(slip_threshold), "--out", tmp], check=True, stdout=subprocess.DEVNULL)
        sub = glob.glob(os.path.join(tmp, "frame.*"))[0]
        with open(os.path.join(sub, "summary.json")) as fh:
            summary = json.load(fh)
        with open(os.path.join(sub, "sliding_z.csv")) as fh:
            return summary, fh.read()


def scalar(sc, key):
    """A summary.json scalar: a single frame's value or a merged frame's mean."""
    return sc[key]["mean"] if isinstance(sc[key], dict) else sc[key]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", required=True)
    ap.add_argument("--rodpile", default="build/rodpile")
    ap.add_argument("--slip-threshold", type=float, default=1e-3)
    ap.add_argument("--t-from", type=float, default=0.0)
    ap.add_argument("--t-to", type=float, default=1e30)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    summary = {"slip_threshold": a.slip_threshold, "t_from": a.t_from, "t_to": a.t_to, "runs": {}}
    rows_all = []
    for run in a.runs:
        name = os.path.basename(os.path.normpath(run))
        t0 = stage_t0(run)
        frames = sorted(glob.glob(os.path.join(run, "traj", "frame.*.dump")))
        per = []
        for fr in frames:
            s, _ = analyze_frame(a.rodpile, fr, a.slip_threshold)
            sc = s["scalars"]
            t = float(s["time"]) - t0
            if not (a.t_from <= t <= a.t_to):
                continue
            row = {"run": name, "stage_time": t}
            row.update({k: scalar(sc, k) for k in KEYS if k in sc})
            per.append(row)
            rows_all.append(row)
        mean = {k: sum(r[k] for r in per) / len(per) for k in KEYS if per and k in per[0]}
        summary["runs"][name] = {"dir": run, "frames": len(per), "mean": mean, "f": collapse_f(run)}
        with open(os.path.join(run, "config.toml")) as fh:
            summary["runs"][name]["slip_window"] = next(
                (float(l.split("=")[1].split("#")[0]) for l in fh if l.startswith("slip_window")), None)
    with open(os.path.join(a.out, "frames.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["run", "stage_time"] + KEYS)
        w.writeheader()
        for r in rows_all:
            w.writerow(r)
    with open(os.path.join(a.out, "summary.json"), "w") as fh:
        json.dump(summary, fh, indent=2)
    print("| run | frames | at cap | spring at cap | damping over cap | opening | slipping | strong: at cap | strong: slipping | slip q90 [d] | f start → end |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, r in summary["runs"].items():
        m = r["mean"]
        f = r["f"]
        fs = f"{f[0][1]:.4f} → {f[1][1]:.4f}" if f else "–"
        print(f"| {name} | {r['frames']} | {m['sliding_fraction']:.3f} | {m['spring_cap_fraction']:.3f} | "
              f"{m['damping_cap_fraction']:.3f} | {m['opening_fraction']:.4f} | {m['slipping_fraction']:.3f} | "
              f"{m['strong_sliding_fraction']:.3f} | {m['strong_slipping_fraction']:.3f} | {m['slip_q90']:.2e} | {fs} |")


if __name__ == "__main__":
    sys.exit(main())
