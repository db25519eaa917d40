#!/usr/bin/env bash
# The test suite in two tiers (README, "Testing"):
#   scripts/test.sh          the CI tier: every unit, CLI and bench-smoke test and the short form of
#                            every validation, in Release, then the same again under ASan/UBSan.
#                            Budget: 15 min from a fresh clone on the 2-core machine, 10 min with
#                            a warm compiler cache (ccache).
#   scripts/test.sh --full   the CI tier plus the long validations (label "slow", val_*_slow) in the
#                            Release pass: for any change to the physics, engine, neighbour list,
#                            protocol or prepare. Budget: 60 min.
# --no-sanitize skips the sanitizer pass. Each pass prints its ten slowest tests and the wall time
# so far before CTest's closing line.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
start=$(date +%s)
full=0
sanitize=1
for arg in "$@"; do
  case "$arg" in
    --full) full=1 ;;
    --no-sanitize) sanitize=0 ;;
    -h | --help)
      sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'
      exit 0
      ;;
    *)
      echo "scripts/test.sh: unknown option '$arg' (allowed: --full, --no-sanitize)" >&2
      exit 2
      ;;
  esac
done
if [ "$full" = 1 ]; then budget=3600; tier=full; slow=ON; select=(); else budget=900; tier=ci; slow=OFF; select=(-LE slow); fi

# run_ctest DIR LABEL [ctest args...]: CTest through scripts/ctest_report.awk; CTest's exit status.
run_ctest() {
  local dir="$1" label="$2"
  shift 2
  set +e
  # Not under stdbuf -oL, which would show each result as it comes: its LD_PRELOAD reaches every
  # test, and `rodpile ... | grep -q` checks then fail on SIGPIPE. CTest writes into the pipe in
  # blocks, so results show a few dozen at a time.
  (cd "$dir" && ctest --output-on-failure -j 2 "$@") 2>&1 |
    awk -v start="$start" -v label="$label" -v budget="$budget" -f "$here/scripts/ctest_report.awk"
  local rc=${PIPESTATUS[0]}
  set -e
  return "$rc"
}

t0=$(date +%s)
bash "$here/scripts/setup.sh" "$here/build" -DRODPILE_SLOW_TESTS=$slow
echo "[test.sh] Release build: $(($(date +%s) - t0)) s"
# The sanitizer build runs beside the Release tests, niced, so that it takes the CPU they leave
# idle (their start-up, the tail of the last tests) and not the time they need (60 s limits).
asan_pid=""
asan_log="$here/build-asan/setup.log"
if [ "$sanitize" = 1 ]; then
  mkdir -p "$here/build-asan"
  t1=$(date +%s)
  # -O1 -g1, not -O2 -g (CMakeLists.txt); the slow and the short validations are never run here,
  # so they are not built either.
  {
    nice -n 15 bash "$here/scripts/setup.sh" "$here/build-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DRODPILE_SANITIZE=ON -DRODPILE_BENCH=OFF -DRODPILE_SLOW_TESTS=OFF
    brc=$?
    echo "[test.sh] ASan/UBSan build, beside the Release tests: $(($(date +%s) - t1)) s"
    exit "$brc"
  } >"$asan_log" 2>&1 &
  asan_pid=$!
fi
rc=0
run_ctest "$here/build" "Release, $tier tier" "${select[@]}" || rc=$?
if [ -n "$asan_pid" ]; then
  brc=0
  wait "$asan_pid" || brc=$?
  tail -n 1 "$asan_log"
  if [ "$brc" != 0 ]; then
    tail -n 40 "$asan_log"
    echo "[test.sh] the ASan/UBSan build failed (log: $asan_log)" >&2
    exit "$brc"
  fi
fi
[ "$rc" = 0 ] || exit "$rc"
if [ "$sanitize" = 1 ]; then
  ASAN_OPTIONS=detect_leaks=0 run_ctest "$here/build-asan" "ASan/UBSan" -LE "slow|release"
fi
