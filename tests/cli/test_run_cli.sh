#!/usr/bin/env bash
# CLI behaviour of `rodpile run` and `rodpile check`: help, version, config errors, every example
# config valid, SIGTERM mid-run then --resume gives the same final state as an uninterrupted run,
# and a damaged checkpoint is refused. Usage: test_run_cli.sh <rodpile> <source-dir>
set -u
rp="$1"
src="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check() {  # check "description" command...
  local what="$1"
  shift
  if "$@"; then echo "ok: $what"; else echo "FAIL: $what"; fail=1; fi
}

check "--version names the version" bash -c "'$rp' --version | grep -q 'rodpile 0\.'"
for sub in run check; do
  check "$sub --help exits 0" bash -c "'$rp' $sub --help >/dev/null"
done
check "unknown command exits 2" bash -c "'$rp' frobnicate 2>/dev/null; test \$? -eq 2"

for f in "$src"/examples/*.toml "$src"/examples/{reduced,central,paper_a1}/*.toml "$src"/tests/data/tiny.toml; do
  check "check ${f#"$src"/}" bash -c "'$rp' check '$f' >/dev/null 2>&1"
done

cat >"$tmp/bad.toml" <<'TOML'
[contact]
mu = -0.5
frobs = 2
[integration]
dt = "fast"
TOML
"$rp" check "$tmp/bad.toml" >"$tmp/bad.out" 2>&1
rc=$?
check "bad config exits 2" test "$rc" -eq 2
check "bad config names the range error with key and line" grep -q "contact.mu = -0.5 (line 2)" "$tmp/bad.out"
check "bad config names the unknown key" grep -q "unknown key 'frobs'" "$tmp/bad.out"
check "bad config names the type error" grep -q "integration.dt (line 5)" "$tmp/bad.out"

# SIGTERM mid-run, then resume: the final state equals that of an uninterrupted run, byte for byte.
# The signal goes when thermo.csv shows the settle under way (t >= 20 tau of 200; a line every 2 tau,
# each appended and closed at once), not after a fixed sleep: so the runs can be short (a few
# seconds under the sanitizers, where a fixed sleep had to leave room for a 40 s run) and the
# signal still lands mid-run on a fast machine.
sets=(--set settle.t_max=200 --set collapse.t_max=100 --progress off)
"$rp" run "$src/tests/data/tiny.toml" --out "$tmp/straight" "${sets[@]}" >/dev/null 2>&1
check "uninterrupted run finished" test -s "$tmp/straight/final.dump"
"$rp" run "$src/tests/data/tiny.toml" --out "$tmp/killed" "${sets[@]}" >/dev/null 2>"$tmp/killed.err" &
pid=$!
for _ in $(seq 1 1200); do
  [ "$(wc -l <"$tmp/killed/thermo.csv" 2>/dev/null || echo 0)" -ge 12 ] && break
  sleep 0.05
done
kill -TERM "$pid"
wait "$pid"
rc=$?
check "SIGTERM stops with exit 130 (got $rc)" test "$rc" -eq 130
check "SIGTERM left a checkpoint" test -s "$tmp/killed/checkpoint.bin"
check "the message says how to resume" grep -q "run --resume" "$tmp/killed.err"
"$rp" run --resume "$tmp/killed" --progress off >/dev/null 2>&1
check "resumed run finished" test -s "$tmp/killed/final.dump"
check "resumed final state is identical" cmp -s "$tmp/straight/final.dump" "$tmp/killed/final.dump"

# A damaged checkpoint is refused with a clear message.
cp -r "$tmp/straight" "$tmp/damaged"
head -c 100 "$tmp/straight/checkpoint.bin" >"$tmp/damaged/checkpoint.bin"
"$rp" run --resume "$tmp/damaged" --progress off >"$tmp/damaged.out" 2>&1
rc=$?
check "truncated checkpoint refused (exit $rc)" test "$rc" -ne 0
check "message says truncated" grep -qi "truncated" "$tmp/damaged.out"
echo "not a checkpoint" >"$tmp/damaged/checkpoint.bin"
"$rp" run --resume "$tmp/damaged" --progress off >"$tmp/damaged2.out" 2>&1
check "foreign checkpoint refused" grep -qi "not a rodpile checkpoint" "$tmp/damaged2.out"

# A fresh run into a directory that holds a checkpoint is refused.
"$rp" run "$src/tests/data/tiny.toml" --out "$tmp/straight" --progress off >"$tmp/again.out" 2>&1
check "refuses to overwrite a checkpointed run" grep -q "already holds a checkpoint" "$tmp/again.out"
# output.vtk = true writes ParaView/VTK frames next to the dumps; VTK's own reader opens them.
"$rp" run "$src/tests/data/tiny.toml" --out "$tmp/vtk" --set output.vtk=true --set settle.t_max=20 \
  --set collapse.t_max=20 --progress off >/dev/null 2>&1
last_vtp=$(ls "$tmp"/vtk/traj/frame.*.vtp 2>/dev/null | tail -n 1)
check "vtk frames written" test -n "$last_vtp"
if /usr/bin/python3 -c 'import vtk' 2>/dev/null; then
  check "VTK reader opens the frame with every rod" /usr/bin/python3 -c "
import vtk, sys
r = vtk.vtkXMLPolyDataReader(); r.SetFileName('$last_vtp'); r.Update()
sys.exit(0 if r.GetOutput().GetNumberOfPoints() == 150 else 1)"
fi

# Issue 30, class "the CLI checks what the config checks": flags go through their keys' validation.
"$rp" run "$src/tests/data/tiny.toml" --threads 99999 --out "$tmp/x" >"$tmp/threads.out" 2>&1
rc=$?
check "--threads out of range exits 2" test "$rc" -eq 2
check "--threads names run.threads and its range" grep -q "run.threads = 99999.*must be in \[0, 4096\]" "$tmp/threads.out"
"$rp" run "$src/tests/data/tiny.toml" --progress fancy --out "$tmp/x" >"$tmp/progress.out" 2>&1
check "--progress names output.progress and its values" grep -q 'output.progress = "fancy".*one of: auto, tty, plain, off' "$tmp/progress.out"
"$rp" run "$src/tests/data/tiny.toml" --out '' >"$tmp/out.out" 2>&1
rc=$?
check "--out '' is refused" bash -c "test $rc -eq 2 && grep -q \"needs a non-empty path\" '$tmp/out.out'"
"$rp" run "$src/tests" >"$tmp/dir.out" 2>&1
check "a config path that is a directory is refused" grep -q "is a directory, not a configuration file" "$tmp/dir.out"
"$rp" check "$src/tests/data/tiny.toml" --set settle.t_max=1e17 >"$tmp/tmax.out" 2>&1
check "a t_max whose step count does not fit is refused" grep -q "settle.t_max = 1e+17.*2^53" "$tmp/tmax.out"
# Class "resume and overwrite say what they do".
"$rp" run --resume "$tmp/straight" >"$tmp/done.out" 2>&1
rc=$?
check "resume of a finished run says so and exits 0" bash -c "test $rc -eq 0 && grep -q 'is finished' '$tmp/done.out'"
"$rp" run --resume "$tmp/nothing-here" >"$tmp/missing.out" 2>&1
check "resume of a missing directory says so" grep -q "does not exist" "$tmp/missing.out"
# rodpile status: what a run directory holds, for people and (with --is) for scripts.
"$rp" status "$tmp/straight" "$tmp/nothing-here" >"$tmp/status.out" 2>&1
check "status says done with the stages" grep -q "straight: done, stages done: prepare, settle, collapse" "$tmp/status.out"
check "status says missing" grep -q "nothing-here: missing" "$tmp/status.out"
check "status --is done of a finished run exits 0" "$rp" status --is done "$tmp/straight"
check "status --is done of a missing run exits 1" bash -c "'$rp' status --is done '$tmp/nothing-here'; test \$? -eq 1"
check "status --is with an unknown status exits 2" bash -c "'$rp' status --is finished '$tmp/straight' 2>/dev/null; test \$? -eq 2"
exit $fail
