#!/usr/bin/env bash
# `rodpile sweep` end to end: validation before any run, the tiny sweep (6 points of a few seconds)
# stopped with SIGTERM after some points are done and run again (no point lost or repeated), a
# failing point recorded with its exit code, the Slurm / GNU parallel exports (same layout), and
# --aggregate with its CSVs. Usage: bash tests/cli/test_sweep.sh BUILD/rodpile SOURCE_DIR
set -euo pipefail
exe="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
src="$(cd "$2" && pwd)"
tmp="$(mktemp -d)"
sweep_pid=""
cleanup() {
  if [ -n "$sweep_pid" ]; then kill -TERM "$sweep_pid" 2>/dev/null || true; fi
  rm -rf "$tmp"
}
trap cleanup EXIT
export OMP_NUM_THREADS=1
export RODPILE_SCRIPTS="$src/scripts/plots"
cd "$tmp"
tiny="$src/examples/sweeps/tiny.toml"

fail() {
  echo "FAIL: $*" >&2
  exit 1
}
ok() { echo "ok: $*"; }
is_done() { grep -qsE '^  "status": "done"' "$1/summary.json"; }
count_done() {
  local n=0
  for d in "$1"/runs/*/; do if is_done "$d"; then n=$((n + 1)); fi; done
  echo "$n"
}

plots=(--no-plots)
if /usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1; then plots=(); fi

"$exe" sweep --help | grep -q -- "--aggregate" || fail "sweep --help lacks --aggregate"
"$exe" --help | grep -q "sweep" || fail "rodpile --help does not list sweep"
ok "help"

# ---- validation happens before anything runs
cat > bad_key.toml <<'EOF'
[base.system]
rods = 150
length = 2.0
aspect = 1.0
[sweep.vary]
"contact.mux" = [0.1, 0.2]
[execution]
out = "bad"
EOF
rc=0
"$exe" sweep bad_key.toml > out.txt 2>&1 || rc=$?
[ "$rc" -eq 2 ] || fail "unknown vary key: exit $rc, expected 2"
grep -q "contact.mux" out.txt || fail "unknown vary key not named: $(cat out.txt)"
[ ! -e bad ] || fail "a sweep directory was created for an invalid sweep"
cat > bad_point.toml <<'EOF'
[base.system]
rods = 150
phi0 = 0.2
aspect = 1.0
[sweep.vary]
"system.length" = [2, 40]
[execution]
out = "bad"
EOF
rc=0
"$exe" sweep bad_point.toml > out.txt 2>&1 || rc=$?
[ "$rc" -eq 2 ] || fail "out-of-range point: exit $rc, expected 2"
grep -q "point l40 (system.length = 40)" out.txt || fail "out-of-range point not named: $(cat out.txt)"
if grep -q "point l2 " out.txt; then fail "the valid point was blamed: $(cat out.txt)"; fi
[ ! -e bad ] || fail "a sweep directory was created for an invalid sweep"
ok "validation errors name the key and the point, nothing runs"

"$exe" sweep "$tiny" --out sw --dry-run | grep -q "mu0.5_seed3" || fail "dry run lacks a point"
[ ! -e sw ] || fail "--dry-run created the sweep directory"

# ---- run, stop mid-way with SIGTERM, run again
"$exe" sweep "$tiny" --out sw --jobs 2 --threads 1 --progress plain --no-aggregate > run1.txt 2>&1 &
sweep_pid=$!
for _ in $(seq 1 1200); do
  [ -d sw/runs ] && [ "$(count_done sw)" -ge 2 ] && break
  kill -0 "$sweep_pid" 2>/dev/null || break
  sleep 0.1
done
kill -TERM "$sweep_pid" 2>/dev/null || true
rc=0
wait "$sweep_pid" || rc=$?
sweep_pid=""
done1=$(count_done sw)
echo "first pass: exit $rc, $done1 of 6 points done"
if [ "$done1" -lt 6 ]; then
  [ "$rc" -eq 130 ] || fail "interrupted sweep: exit $rc, expected 130 ($(tail -5 run1.txt))"
  grep -q "signal 15" run1.txt || fail "the sweep did not report the signal"
else
  echo "note: every point finished before the signal arrived; the resume path is not exercised"
fi
for d in sw/runs/*/; do
  if is_done "$d"; then md5sum "$d/summary.json" >> done_before.md5; fi
done
[ -s done_before.md5 ] || fail "no point was done before the stop"
grep -q '"status": "interrupted"\|"status": "done"' sw/sweep.json || fail "manifest lacks statuses"

"$exe" sweep "$tiny" --out sw --jobs 2 --threads 1 --progress plain --no-aggregate > run2.txt 2>&1 ||
  fail "second pass failed: $(tail -5 run2.txt)"
[ "$(count_done sw)" -eq 6 ] || fail "after the second pass $(count_done sw) of 6 points are done"
md5sum -c --quiet done_before.md5 || fail "a finished point was run again (its summary.json changed)"
while read -r _ f; do
  id=$(basename "$(dirname "$f")")
  if grep -q "start  $id" run2.txt; then fail "finished point $id was started again"; fi
done < done_before.md5
for d in sw/runs/*/; do
  n=$(grep -c "stage collapse done" "$d/log.txt" || true)
  [ "$n" -eq 1 ] || fail "$d: 'stage collapse done' appears $n times in log.txt"
done
resumed=$(grep -c "(resume)" run2.txt || true)
echo "second pass: $resumed point(s) resumed from a checkpoint"
/usr/bin/python3 - sw/sweep.json <<'EOF' || fail "manifest check"
import json, sys
m = json.load(open(sys.argv[1]))
assert m["counts"]["done"] == 6, m["counts"]
assert len(m["points"]) == 6
assert len({p["id"] for p in m["points"]}) == 6
for p in m["points"]:
    assert p["status"] == "done", p
    assert p["dir"] == "runs/" + p["id"]
    assert set(p["params"]) == {"contact.mu", "run.seed"}, p
EOF
"$exe" sweep "$tiny" --out sw --progress plain --no-aggregate > run3.txt 2>&1 || fail "third pass failed"
if grep -q "start " run3.txt; then fail "third pass started a run although all are done"; fi
ok "stop + rerun: every point done exactly once"

# ---- aggregate
"$exe" sweep --aggregate sw "${plots[@]}" > agg.txt || fail "aggregate failed"
head -1 sw/aggregate/f_vs_mu.csv | grep -q "^l,mu,f_mean,f_sem" || fail "f_vs_mu.csv header"
[ "$(wc -l < sw/aggregate/f_vs_mu.csv)" -eq 3 ] || fail "f_vs_mu.csv: expected 2 rows"
awk -F, 'NR > 1 && $8 != 3 { exit 1 }' sw/aggregate/f_vs_mu.csv || fail "f_vs_mu.csv: n_runs != 3"
awk -F, 'NR > 1 && ($3 < 0 || $3 > 1) { exit 1 }' sw/aggregate/f_vs_mu.csv || fail "f out of [0, 1]"
[ "$(wc -l < sw/aggregate/mu_c.csv)" -eq 2 ] || fail "mu_c.csv: expected one row (l = 2)"
grep -qE "^2,.*,(ok|always_collapses|always_stands|multiple_crossings|rising)," sw/aggregate/mu_c.csv ||
  fail "mu_c.csv row: $(cat sw/aggregate/mu_c.csv)"
[ "$(wc -l < sw/aggregate/compaction.csv)" -eq 3 ] || fail "compaction.csv: expected 2 rows"
grep -q "| length l |" sw/aggregate/compaction.md || fail "compaction.md"
[ "$(wc -l < sw/aggregate/runs.csv)" -eq 7 ] || fail "runs.csv: expected 6 runs"
if [ ${#plots[@]} -eq 0 ]; then
  [ -s sw/aggregate/sweep_fig4.png ] && [ -s sw/aggregate/sweep_fig5.png ] || fail "plots missing"
fi
cat agg.txt
ok "aggregate"

# ---- a failing point is recorded, the others go on
cat > failing.toml <<EOF
base = "base.toml"
[sweep.vary]
"integration.dt" = [0.01, 1.0]   # 1.0: above the stability limit, fails at run time
[execution]
out = "fl"
EOF
sed -n '/^\[base\./,/^\[sweep\]/p' "$tiny" | sed '/^\[sweep\]/d; s/^\[base\./[/' > base.toml
rc=0
"$exe" sweep failing.toml --jobs 2 --progress plain --no-aggregate > fail.txt 2>&1 || rc=$?
[ "$rc" -eq 1 ] || fail "sweep with a failing point: exit $rc, expected 1"
is_done fl/runs/dt0.01 || fail "the good point did not finish"
[ -s fl/runs/dt1/stderr.txt ] || fail "no stderr.txt for the failed point"
/usr/bin/python3 - fl/sweep.json <<'EOF' || fail "failed point not recorded"
import json, sys
m = json.load(open(sys.argv[1]))
p = {q["id"]: q for q in m["points"]}
assert p["dt1"]["status"] == "failed" and p["dt1"]["exit_code"] != 0, p["dt1"]
assert any("stability" in l for l in p["dt1"]["stderr_tail"]), p["dt1"]
assert p["dt0.01"]["status"] == "done"
EOF
ok "failed point recorded with exit code and stderr tail"

# ---- exports: same layout; jobs.txt lines run with a plain shell, then aggregate
"$exe" sweep "$tiny" --out sw --export slurm > exp.txt || fail "--export slurm"
bash -n sw/sweep.slurm || fail "sweep.slurm is not valid bash"
grep -q "#SBATCH --array=0-5" sw/sweep.slurm || fail "sweep.slurm array range"
SLURM_ARRAY_TASK_ID=0 bash sw/sweep.slurm | grep -q "already done" || fail "slurm task of a done point did not skip"
cat > two.toml <<EOF
base = "base.toml"
[sweep.vary]
"run.seed" = [1, 2]
[execution]
out = "par"
EOF
"$exe" sweep two.toml --export parallel > exp.txt || fail "--export parallel"
[ "$(wc -l < par/jobs.txt)" -eq 2 ] || fail "jobs.txt: expected 2 lines"
while read -r line; do sh -c "$line" > /dev/null 2>&1 || fail "jobs.txt line failed: $line"; done < par/jobs.txt
[ "$(count_done par)" -eq 2 ] || fail "jobs.txt did not finish both points"
"$exe" sweep --aggregate par --no-plots > /dev/null || fail "aggregate of the parallel export"
[ "$(wc -l < par/aggregate/runs.csv)" -eq 3 ] || fail "runs.csv of the parallel export"
ok "slurm and parallel exports"

# ---- GNU parallel runs the exported jobs.txt for real; its aggregate equals the local sweep's
if command -v parallel > /dev/null; then
  "$exe" sweep "$tiny" --out gp --export parallel > exp.txt || fail "--export parallel (gp)"
  parallel --will-cite -j 2 < gp/jobs.txt > gp.txt 2>&1 || fail "GNU parallel failed: $(tail -3 gp.txt)"
  [ "$(count_done gp)" -eq 6 ] || fail "GNU parallel did not finish the 6 points"
  "$exe" sweep --aggregate gp --no-plots > /dev/null || fail "aggregate of the GNU parallel run"
  for f in f_vs_mu.csv compaction.csv mu_c.csv; do
    cmp -s sw/aggregate/$f gp/aggregate/$f || fail "GNU parallel's $f differs from the local sweep's"
  done
  ok "GNU parallel ran jobs.txt; aggregate equals the local sweep's"
else
  echo "skip: GNU parallel is not installed (scripts/setup.sh installs it)"
fi

# ---- one writer per sweep directory; points locked by live runs are skipped and reported
cat > slow.toml <<EOF
base = "base.toml"
[sweep.vary]
"run.seed" = [1, 2, 3]
"settle.t_max" = [4000.0]
[execution]
out = "lk"
jobs = 1
EOF
"$exe" sweep slow.toml --progress off --no-aggregate > lk1.txt 2>&1 &
first=$!
for _ in $(seq 50); do [ -f lk/.rodpile.lock ] && break; sleep 0.1; done
rc=0
"$exe" sweep slow.toml --progress off --no-aggregate > lk2.txt 2>&1 || rc=$?
kill -TERM "$first" 2> /dev/null || true
wait "$first" || true
[ "$rc" -eq 4 ] || fail "a second sweep of a running sweep directory: exit $rc, expected 4 ($(cat lk2.txt))"
grep -q "sweep directory lk is locked by pid $first" lk2.txt || fail "the refusal does not name the holder: $(cat lk2.txt)"
sleep 1000 &
holder=$!
# Every point "being written" by a live process (as by Slurm tasks): none is started, each is reported.
for pt in $(ls lk/runs); do
  printf 'pid %s\nhost %s\nstart 0\nsince now\ncommand rodpile run\n' "$holder" "$(hostname)" > "lk/runs/$pt/.rodpile.lock"
done
pt=$(ls lk/runs | head -1)
rc=0
timeout 50 "$exe" sweep slow.toml --progress plain --no-aggregate --jobs 2 > lk3.txt 2>&1 || rc=$?
kill "$holder" 2> /dev/null || true
grep -q "skip   $pt: locked by pid $holder" lk3.txt || fail "the locked point was not reported: $(cat lk3.txt)"
[ "$rc" -eq 75 ] || fail "a sweep with locked points: exit $rc, expected 75"
grep -q "3 skipped as locked" lk3.txt || fail "the summary does not count the locked points: $(tail -2 lk3.txt)"
if grep -q "start " lk3.txt; then fail "a locked point was started"; fi
ok "one writer per sweep directory; locked points skipped"
echo "all sweep CLI checks passed"
