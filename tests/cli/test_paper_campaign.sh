#!/usr/bin/env bash
# scripts/paper_campaign.py end to end on a one-point campaign (the tiny column): a run stopped
# mid-way is parked into results/, its run directory deleted (another machine), then unpacked,
# resumed and harvested; its N_out(t) and final state equal an uninterrupted run's byte for byte,
# and the report lists it as done with its engine.
# Usage: bash tests/cli/test_paper_campaign.sh BUILD/rodpile SOURCE_DIR
set -euo pipefail
exe="$1"
src="$2"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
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
[{"id": "tiny", "group": "test", "config": "$src/tests/data/tiny.toml",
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
# Another machine: only results/ exists.
rm -rf "$tmp/runs"
plan parked || fail "plan does not show the point parked"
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
"${camp[@]}" run "${opts[@]}" >"$tmp/run3.out" 2>&1
! grep -q "tiny:" "$tmp/run3.out" || fail "a committed point was run again"
echo "ok"
