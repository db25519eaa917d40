#!/usr/bin/env bash
# scripts/paper_campaign.py end to end on a one-point campaign (the tiny column): a run stopped
# mid-way is parked into results/, its run directory deleted (another machine), then unpacked,
# resumed and harvested; its N_out(t) and final state equal an uninterrupted run's byte for byte,
# and the report lists it as done with its engine and aggregates it as a scan point (every section
# of the report: tests/cli/test_paper_report.sh).
# Usage: bash tests/cli/test_paper_campaign.sh BUILD/rodpile SOURCE_DIR
set -euo pipefail
exe="$1"
src="$2"
tmp="$(mktemp -d)"
trap '[ -n "${KEEP:-}" ] && echo "kept $tmp" || rm -rf "$tmp"' EXIT
export OMP_NUM_THREADS=1
export RODPILE="$exe"
py=/usr/bin/python3
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
sets=(--set settle.t_max=200 --set collapse.t_max=100)
"$exe" run "$src/tests/data/tiny.toml" --out "$tmp/straight" "${sets[@]}" --threads 1 --progress off >/dev/null 2>&1
cat >"$tmp/points.json" <<JSON
[{"id": "tiny", "group": "scan", "config": "$src/tests/data/tiny.toml",
  "sets": ["settle.t_max=200", "collapse.t_max=100"], "cpu_h": 0.01}]
JSON
camp=("$py" "$src/scripts/paper_campaign.py")
opts=(--points "$tmp/points.json" --runs "$tmp/runs" --results "$tmp/results")
# (plan's output goes to a file first: grep -q on a pipe would close it early, and under pipefail
# the script's broken pipe would fail the line.)
plan() { "${camp[@]}" plan "${opts[@]}" >"$tmp/plan.out" && grep -q "^tiny .* $1" "$tmp/plan.out"; }
plan pending || fail "plan does not show the point pending"
# Stopped mid-way (when thermo.csv has 12 rows: t = 22 of 300), as the deadline stops a point.
"${camp[@]}" run "${opts[@]}" --stop-at-rows 12 >"$tmp/run1.out" 2>&1
grep -q "tiny: stopped (exit 130)" "$tmp/run1.out" || fail "the point was not stopped: $(cat "$tmp/run1.out")"
plan local || fail "plan does not show the run directory"
"${camp[@]}" park "${opts[@]}" >/dev/null
[ -s "$tmp/results/tiny/resume/checkpoint.bin.gz" ] || fail "park wrote no compressed checkpoint"
[ -s "$tmp/results/tiny/resume/settle.dump.gz" ] || [ -s "$tmp/results/tiny/resume/prepare.dump.gz" ] ||
  fail "park carried no stage dump"
[ ! -e "$tmp/results/tiny/resume/prepare.contacts.dump.gz" ] || fail "park carried the prepare's contact dump"
# Another machine: only results/ exists.
rm -rf "$tmp/runs"
plan parked || fail "plan does not show the point parked"
# A parked point's time so far is its thermo.csv's last wall_s (its summary counts only finished
# stages): the CPU-hours that plan and the report give it.
"$py" - "$src/scripts" "$tmp/points.json" "$tmp/results" <<'PY' || fail "a parked point counts no time spent"
import gzip, json, sys
sys.path.insert(0, sys.argv[1])
import paper_campaign as pc
p = json.load(open(sys.argv[2]))[0]
rows = gzip.open(f"{sys.argv[3]}/tiny/resume/thermo.csv.gz", "rt").read().splitlines()
want = float(rows[-1].split(",")[rows[0].split(",").index("wall_s")])
got = pc.thermo_wall_s(p, "parked", None, sys.argv[3])
used, _ = pc.hours(p, "parked", None, None, sys.argv[3])
assert want > 0 and got == want and abs(used * 3600 - want) < 1e-9, (want, got, used)
PY
"${camp[@]}" run "${opts[@]}" >"$tmp/run2.out" 2>&1
grep -q "tiny: resume" "$tmp/run2.out" || fail "the parked point was not resumed: $(cat "$tmp/run2.out")"
grep -q "tiny: done, harvested" "$tmp/run2.out" || fail "the point was not harvested: $(cat "$tmp/run2.out")"
[ ! -e "$tmp/results/tiny/resume" ] || fail "the harvest left resume/ behind"
cmp -s "$tmp/straight/collapse_nout.csv" "$tmp/results/tiny/collapse_nout.csv" || fail "N_out(t) differs"
cmp -s "$tmp/straight/final.dump" "$tmp/runs/tiny/final.dump" || fail "the final state differs"
[ -s "$tmp/results/tiny/analysis/fout.csv" ] || fail "no analysis harvested"
$py -c "import json,sys; s=json.load(open('$tmp/results/tiny/summary.json')); sys.exit(0 if s['status']=='done' and len(s['engines'])==1 else 1)" ||
  fail "summary.json is not done with one engine"
"${camp[@]}" report "${opts[@]}" >/dev/null
grep -q "| tiny | done |" "$tmp/results/report.md" || fail "the report does not list the point as done"
# The point is in the group "scan": the report aggregates it with rodpile's sweep code (Figs. 4, 5).
grep -q "^2,0.1," "$tmp/results/scan/f_vs_mu.csv" || fail "no f(mu) row for l = 2, mu = 0.1 in scan/f_vs_mu.csv"
grep -q "^## Figs. 4 and 5" "$tmp/results/report.md" || fail "the report has no scan section"
"${camp[@]}" run "${opts[@]}" >"$tmp/run3.out" 2>&1
! grep -q "tiny:" "$tmp/run3.out" || fail "a committed point was run again"
# A point whose definition changes (here its sets) is not resumed from the run directory of the
# old one: that directory is stale, moved aside (kept) and the point starts afresh.
sed 's/"tiny"/"tiny2"/' "$tmp/points.json" >"$tmp/points2.json"
opts2=(--points "$tmp/points2.json" --runs "$tmp/runs" --results "$tmp/results")
"${camp[@]}" run "${opts2[@]}" --stop-at-rows 12 >"$tmp/run4.out" 2>&1
grep -q "tiny2: stopped" "$tmp/run4.out" || fail "tiny2 was not stopped: $(cat "$tmp/run4.out")"
sed -i 's/collapse.t_max=100/collapse.t_max=90/' "$tmp/points2.json"
"${camp[@]}" plan "${opts2[@]}" >"$tmp/plan.out"
grep -q "^tiny2 .* stale" "$tmp/plan.out" || fail "plan does not show the redefined point stale: $(cat "$tmp/plan.out")"
"${camp[@]}" run "${opts2[@]}" >"$tmp/run5.out" 2>&1
grep -q "tiny2: its run directory was made under another definition" "$tmp/run5.out" &&
  grep -q "tiny2: start" "$tmp/run5.out" && grep -q "tiny2: done, harvested" "$tmp/run5.out" ||
  fail "the stale point was not restarted afresh: $(cat "$tmp/run5.out")"
[ -d "$tmp/runs/tiny2.stale-1" ] || fail "the stale run directory was not kept aside"
grep -q '"collapse.t_max=90"' "$tmp/results/tiny2/campaign_point.json" || fail "the harvest lacks the point record"
# start_from: a point whose prepare and settle are another point's goes on from that point's end
# (rodpile run --branch) when its finished run directory is here, and computes what a run from
# scratch does, byte for byte; a child that differs in a key acting before the parent's end (here
# contact.mu) starts from scratch.
"$exe" run "$src/tests/data/tiny.toml" --out "$tmp/straight3" --set settle.t_max=200 --set collapse.t_max=100 \
  --set collapse.until_rest=true --set output.dump_interval=10 --threads 1 --progress off >/dev/null 2>&1
cat >"$tmp/points3.json" <<JSON
[{"id": "par", "group": "table1", "config": "$src/tests/data/tiny.toml",
  "sets": ["run.stages=[\"prepare\", \"settle\"]", "settle.t_max=200"], "cpu_h": 0.01},
 {"id": "kid", "group": "fig10", "config": "$src/tests/data/tiny.toml", "start_from": "par",
  "sets": ["settle.t_max=200", "collapse.t_max=100", "collapse.until_rest=true", "output.dump_interval=10"],
  "cpu_h": 0.01},
 {"id": "kidmu", "group": "fig10", "config": "$src/tests/data/tiny.toml", "start_from": "par",
  "sets": ["settle.t_max=200", "collapse.t_max=100", "contact.mu=0.2"], "cpu_h": 0.01}]
JSON
opts3=(--points "$tmp/points3.json" --runs "$tmp/runs3" --results "$tmp/results3" --jobs 1)
"${camp[@]}" run "${opts3[@]}" >"$tmp/run6.out" 2>&1
grep -q "kid: start from par's end" "$tmp/run6.out" || fail "kid did not start from par's end: $(cat "$tmp/run6.out")"
grep -q "kid: done, harvested" "$tmp/run6.out" || fail "kid was not harvested: $(cat "$tmp/run6.out")"
cmp -s "$tmp/straight3/final.dump" "$tmp/runs3/kid/final.dump" || fail "the branched point's final state differs"
cmp -s "$tmp/straight3/collapse_nout.csv" "$tmp/results3/kid/collapse_nout.csv" || fail "the branched N_out(t) differs"
cmp -s "$tmp/straight3/config.toml" "$tmp/runs3/kid/config.toml" || fail "the branched config differs"
cmp -s "$tmp/straight3/settle.dump" "$tmp/runs3/kid/settle.dump" || fail "the branch lacks the parent's settled state"
$py -c "import json,sys; r=json.load(open('$tmp/results3/kid/campaign_point.json')); sys.exit(0 if r['branched_from']['point']=='par' else 1)" ||
  fail "the harvested point record does not say where it branched from"
grep -q "kidmu: from scratch, not from par's end: contact.mu differs" "$tmp/run6.out" &&
  grep -q "kidmu: start$" "$tmp/run6.out" && grep -q "kidmu: done, harvested" "$tmp/run6.out" ||
  fail "kidmu did not start from scratch: $(cat "$tmp/run6.out")"
# A branch's CPU time is its own: an unfinished branch's summary (no wall_s yet) lists the
# parent's finished stages, which cpu_seconds leaves out.
"$py" - "$src/scripts" "$tmp/runs3/kid/summary.json" <<'PY' || fail "a branch counts its parent's CPU time"
import json, sys
sys.path.insert(0, sys.argv[1])
import paper_campaign as pc
s = json.load(open(sys.argv[2]))
own = [st for st in s["stages"] if st["end_time"] > s["branch"]["time"]]
assert [st["name"] for st in own] == ["collapse"], own
s.pop("wall_s")
assert abs(pc.cpu_seconds(s) - own[0]["wall_s"]) < 1e-12, (pc.cpu_seconds(s), own)
PY
# Every point of the real campaign is a valid config (rodpile check: keys, ranges, string quoting).
(cd "$src" && $py - "$exe" <<'PY') || fail "a campaign point does not pass rodpile check"
import subprocess, sys
sys.path.insert(0, "scripts")
import paper_campaign
bad = 0
for p in paper_campaign.default_points():
    cmd = [sys.argv[1], "check", p["config"]] + [x for kv in p["sets"] for x in ("--set", kv)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        bad += 1
        print(p["id"], (r.stdout + r.stderr).strip().splitlines()[-1], file=sys.stderr)
sys.exit(1 if bad else 0)
PY
echo "ok"
