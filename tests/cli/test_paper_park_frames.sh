#!/usr/bin/env bash
# scripts/paper_campaign.py's park carries, of a figure point's traj/ frames, only those nearest
# the figure's moments (MOMENTS: Fig. 10 at t = 300 after the walls go) once the run has passed
# them, with their contact dumps; unpark puts them back byte for byte. A run directory is laid out
# by hand (frames every 100 tau from the walls' removal at t0 = 1000), so no simulation runs.
# Usage: bash tests/cli/test_paper_park_frames.sh BUILD/rodpile SOURCE_DIR
set -euo pipefail
src="$2"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
RODPILE="$1" /usr/bin/python3 - "$src/scripts" "$tmp" <<'PY'
import filecmp, json, os, sys
sys.path.insert(0, sys.argv[1])
import paper_campaign as pc

tmp = sys.argv[2]
T0 = 1000.0  # the settle's end time: the walls go [tau]


def lay_out(runs, pid, rel_times):
    run = os.path.join(runs, pid)
    os.makedirs(os.path.join(run, "traj"))
    with open(os.path.join(run, "checkpoint.bin"), "wb") as fh:
        fh.write(os.urandom(4096))
    with open(os.path.join(run, "summary.json"), "w") as fh:
        json.dump({"status": "running", "stages": [{"name": "prepare", "status": "done", "end_time": 0.0},
                                                   {"name": "settle", "status": "done", "end_time": T0}]}, fh)
    for k, t in enumerate(rel_times):
        step = 100000 + 10000 * k
        for kind in ("frame", "contacts"):
            with open(os.path.join(run, "traj", f"{kind}.{step:012d}.dump"), "w") as fh:
                fh.write(f"ITEM: TIME\n{T0 + t!r}\nITEM: TIMESTEP\n{step}\n{kind} {os.urandom(8).hex()}\n")
    return run


def check(cond, msg):
    if not cond:
        sys.exit("FAIL: " + msg)


runs, results = os.path.join(tmp, "runs"), os.path.join(tmp, "results")
# Past the moment: frames at 0, 100, ..., 500 (+ a hair of round-off) after the walls.
run = lay_out(runs, "f10", [0.0, 100.0, 200.0, 300.0000001, 400.0, 500.0])
p = {"id": "f10", "group": "fig10"}
check(pc.MOMENTS["fig10"] == [300.0], "Fig. 10's moment is not t = 300")
check(pc.park(p, runs, results), "park refused a run with a checkpoint")
carried = sorted(os.listdir(os.path.join(results, "f10", "resume", "traj")))
want = ["contacts.000000130000.dump.gz", "frame.000000130000.dump.gz"]
check(carried == want, f"park carried {carried}, not the t = 300 frame and its contacts {want}")
# Another machine: only results/ exists; unpark lays the frames back where analyze reads them.
runs2 = os.path.join(tmp, "runs2")
pc.unpark(p, runs2, results)
for name in ("checkpoint.bin", "summary.json", "traj/frame.000000130000.dump", "traj/contacts.000000130000.dump"):
    check(filecmp.cmp(os.path.join(run, name), os.path.join(runs2, "f10", name), shallow=False),
          f"unpark did not give {name} back byte for byte")
check(sorted(os.listdir(os.path.join(runs2, "f10", "traj"))) == [w[:-3] for w in want],
      "unpark laid out other frames")
# The moment's frame a hair before t = 300 by round-off, and the last one: still carried.
run = lay_out(runs, "hair", [0.0, 100.0, 200.0, 299.9999999])
pc.park({"id": "hair", "group": "fig10"}, runs, results)
check(sorted(os.listdir(os.path.join(results, "hair", "resume", "traj"))) == [
    "contacts.000000130000.dump.gz", "frame.000000130000.dump.gz"], "a frame a hair before the moment was not carried")
# Not at the moment yet (last frame at t = 250): nothing to carry, the resumed run writes it.
lay_out(runs, "early", [0.0, 100.0, 250.0])
pc.park({"id": "early", "group": "fig10"}, runs, results)
check(not os.path.exists(os.path.join(results, "early", "resume", "traj")), "park carried a frame before the moment")
check(os.path.exists(os.path.join(results, "early", "resume", "checkpoint.bin.gz")), "park wrote no checkpoint")
# A scan point has no figure moments: its park carries no frames.
lay_out(runs, "scan", [0.0, 300.0, 600.0])
pc.park({"id": "scan", "group": "scan"}, runs, results)
check(not os.path.exists(os.path.join(results, "scan", "resume", "traj")), "a scan point's park carried frames")
# A dump without a TIME header is not taken for a frame at some time.
check(pc.dump_time(os.path.join(run, "checkpoint.bin")) is None, "dump_time read a time from a non-dump")
print("ok")
PY
