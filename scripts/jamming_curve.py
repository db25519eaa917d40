#!/usr/bin/python3
"""The jamming curve of the preparation protocols (docs/validation.md, "Preparation and jamming").

For each rod length l, protocol and seed, find the packing fraction at which `rodpile run` with
the single stage prepare stops removing the overlaps (summary.json: overlaps_removed), by
bisection over system.phi0 on fresh runs: each trial is the whole protocol from its random start,
as a user would run it. The compress protocol's first trial, aimed above jamming, also reports
phi_jam (the first compression step that jammed), which brackets the bisection.

One small JSON file per (protocol, l, seed) under results/jamming/ (committed; a file that
exists is skipped, so an interrupted campaign resumes). Run directories go to a scratch folder
outside the work tree.

usage: scripts/jamming_curve.py [--rodpile build/rodpile] [--out results/jamming]
                                [--scratch /tmp/rodpile-jamming] [--protocols compress,inflate]
                                [--lengths 40,20,10,5,2,0.1] [--seeds 1,2,3] [--threads 1]
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from run_layer import stages  # noqa: E402  (summary.json by the code base's one rule)

# Rods per length: the cube must keep L >= 2 (l + d) (minimum image) up to the highest trial
# density, and short rods get a few hundred for statistics.
# 39, 19 and 9 test the other reading of the paper's l (total length l + d, docs/model.md).
N_OF = {40: 2600, 39: 2600, 20: 1600, 19: 1600, 10: 700, 9: 700, 5: 500, 2: 500, 0.1: 500}
# Bisection brackets [lo, hi] of phi0 (hi above every protocol's jamming density).
BRACKET = {40: (0.05, 0.14), 39: (0.05, 0.14), 20: (0.12, 0.30), 19: (0.12, 0.30), 10: (0.25, 0.46),
           9: (0.25, 0.46), 5: (0.40, 0.60), 2: (0.50, 0.68), 0.1: (0.55, 0.70)}
REL_TOL = 0.004  # stop when (hi - lo) / hi is below this
# FIRE budget of the minimisation at phi0 (the default 200000 only makes jammed trials slower: a
# state whose overlaps are not removed after 50000 steps counts as jammed).
MAX_STEPS = 50000


def v_p(l):
    return math.pi * l / 4 + math.pi / 6


def run_trial(args, l, protocol, seed, phi0):
    """One prepare run; returns its summary entry for the prepare stage, plus the wall time."""
    n = N_OF[l]
    tag = f"{protocol}_l{l:g}_s{seed}_phi{phi0:.5f}"
    cfg_path = os.path.join(args.scratch, tag + ".toml")
    out_dir = os.path.join(args.scratch, tag)
    with open(cfg_path, "w") as f:
        f.write(f"""[run]
name = "jam"
seed = {seed}
threads = {args.threads}
stages = ["prepare"]
[system]
length = {l}
rods = {n}
phi0 = {phi0}
aspect = 1.0
[prepare]
protocol = "{protocol}"
max_steps = {MAX_STEPS}
[output]
progress = "off"
""")
    t0 = time.time()
    p = subprocess.run([args.rodpile, "run", cfg_path, "--out", out_dir, "--overwrite"],
                       capture_output=True, text=True)
    wall = time.time() - t0
    if p.returncode != 0:
        sys.exit(f"rodpile failed for {tag}:\n{p.stderr}")
    with open(os.path.join(out_dir, "summary.json")) as f:
        s = json.load(f)
    prep = stages(s)["prepare"]
    shutil.rmtree(out_dir, ignore_errors=True)
    keep = {k: prep.get(k) for k in ("phi0", "overlaps_removed", "stop", "max_overlap", "energy",
                                     "minimizer_steps", "phi_jam", "phi_start")}
    keep["overlaps"] = prep.get("overlaps")
    keep["order_parameter"] = prep["orientation"]["order_parameter"]
    keep["order_parameter_error"] = prep["orientation"]["order_parameter_error"]
    keep["nematic_S"] = prep["orientation"]["nematic_S"]
    keep["wall_s"] = wall
    return keep


def jamming_point(args, l, protocol, seed):
    lo, hi = BRACKET[l]
    trials = []
    if protocol == "compress":
        t = run_trial(args, l, protocol, seed, hi)
        trials.append(t)
        if t["overlaps_removed"]:
            sys.exit(f"l = {l}: compress reached phi0 = {hi} without overlaps; raise BRACKET")
        if t["phi_jam"]:
            hi = t["phi_jam"]
            lo = max(lo, hi / 1.02 ** 2)
    while (hi - lo) / hi > REL_TOL:
        mid = 0.5 * (lo + hi)
        t = run_trial(args, l, protocol, seed, mid)
        trials.append(t)
        if t["overlaps_removed"]:
            lo = mid
        else:
            hi = mid
        print(f"  {protocol} l={l:g} seed={seed}: phi0 {mid:.5f} -> "
              f"{'clean' if t['overlaps_removed'] else 'jammed'} ({t['wall_s']:.1f} s)", flush=True)
    return {"protocol": protocol, "l": l, "seed": seed, "N": N_OF[l], "phi_lo": lo, "phi_hi": hi,
            "phi_J": 0.5 * (lo + hi), "criterion": f"largest overlap <= prepare.max_overlap = 1e-3 d within prepare.max_steps = {MAX_STEPS}",
            "trials": trials}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rodpile", default="build/rodpile")
    ap.add_argument("--out", default="results/jamming")
    ap.add_argument("--scratch", default="/tmp/rodpile-jamming")
    ap.add_argument("--protocols", default="compress,inflate")
    ap.add_argument("--lengths", default="40,20,10,5,2,0.1")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    os.makedirs(args.scratch, exist_ok=True)
    lengths = [float(x) if "." in x else int(x) for x in args.lengths.split(",")]
    for protocol in args.protocols.split(","):
        for l in lengths:
            for seed in [int(s) for s in args.seeds.split(",")]:
                path = os.path.join(args.out, f"{protocol}_l{l:g}_s{seed}.json")
                if os.path.exists(path):
                    continue
                t0 = time.time()
                r = jamming_point(args, l, protocol, seed)
                r["wall_s"] = time.time() - t0
                tmp = path + ".tmp"
                with open(tmp, "w") as f:
                    json.dump(r, f, indent=1)
                os.replace(tmp, path)
                print(f"{protocol} l={l:g} seed={seed}: phi_J in [{r['phi_lo']:.4f}, {r['phi_hi']:.4f}] "
                      f"({r['wall_s']:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
