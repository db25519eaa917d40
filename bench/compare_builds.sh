#!/usr/bin/env bash
# A/B of two builds on the same cached packings, interleaved so that a change of machine load hits
# both alike; prints the rate of each and the ratio B/A per case (median over the repeats).
# Usage: bench/compare_builds.sh BUILD_A BUILD_B [--repeat R] [--steps S] [--threads T] [--cases "l0 l10 l40"]
#                                [--wall] [--best] [--n N]
# The rate is rod-steps per CPU second of the process (--wall: per wall second). With one thread
# on a shared machine the CPU rate is the fair one; with threads use --wall on an idle machine.
# --best takes the best (highest) rate of the repeats instead of the median: on a VM whose
# neighbours slow it down at random, interference only ever lowers a rate.
# --n picks the packing size (default 6144; 18432 for the tiled ones of run_bench.sh).
# The packings come from BUILD_B/bench-cache (made by run_bench.sh) or $BENCH_CACHE; both builds need rodpile_bench.
set -euo pipefail
a="$1" b="$2"
shift 2
repeat=3 steps=300 threads=1 cases="l0 l10 l40" metric=cpu_s pick=median nrods=6144
while [ $# -gt 0 ]; do
  case "$1" in
    --repeat) repeat="$2" ;;
    --steps) steps="$2" ;;
    --threads) threads="$2" ;;
    --cases) cases="$2" ;;
    --n) nrods="$2" ;;
    --wall) metric=s; shift; continue ;;
    --best) pick=best; shift; continue ;;
    *) echo "compare_builds.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift 2
done
for d in "$a" "$b"; do
  [ -x "$d/rodpile_bench" ] || { echo "compare_builds.sh: $d/rodpile_bench not found" >&2; exit 2; }
done
rate() {  # BUILD FILE -> rod-steps/s and checksum
  "$1/rodpile_bench" run --in "$2" --steps "$steps" --threads "$threads" --warmup 50 --label ab 2>/dev/null |
    sed -n "s/.*rod_steps_per_${metric}=\([^ ]*\).*checksum=\([^ ]*\).*/\1 \2/p"
}
median() { sort -g | awk '{v[NR]=$1} END {print (NR % 2) ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2}'; }
best() { sort -g | tail -1; }
for c in $cases; do
  f="${BENCH_CACHE:-$b/bench-cache}/packing_${c}_N${nrods}.dump"
  [ -f "$f" ] || { echo "compare_builds.sh: $f missing (run bench/run_bench.sh --build $b first)" >&2; exit 2; }
  ra=() rb=() ca="" cb=""
  for ((k = 0; k < repeat; ++k)); do
    read -r x ca < <(rate "$a" "$f"); ra+=("$x")
    read -r y cb < <(rate "$b" "$f"); rb+=("$y")
  done
  ma=$(printf '%s\n' "${ra[@]}" | $pick)
  mb=$(printf '%s\n' "${rb[@]}" | $pick)
  same=$([ "$ca" = "$cb" ] && echo yes || echo no)
  awk -v c="$c" -v a="$ma" -v b="$mb" -v s="$same" -v t="$threads" -v m="$metric" -v p="$pick" \
    'BEGIN {printf "RESULT case=%s threads=%s rate=rod_steps_per_%s (%s) A=%.3e B=%.3e ratio_B_over_A=%.3f same_checksum=%s\n", c, t, m, p, a, b, b / a, s}'
done
