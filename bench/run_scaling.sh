#!/usr/bin/env bash
# Cost per rod-step versus N at fixed density (l = 10, phi = 0.42), 1 and 2 threads, and the
# memory per rod (docs/performance.md). N = 1000 is its own minimised packing (cubic box); the
# larger systems repeat the cached N = 6144 packing of run_bench.sh (same density and local
# structure) up to 6 x 6 x 5 = 1 105 920 rods. The copies are stored in random order (as generated
# rods are), so the rate does not profit from an order that happens to be spatial; --ordered keeps
# them copy by copy.
# Usage: bench/run_scaling.sh [--build DIR] [--threads "1 2"] [--max-tiles "6 6 5"] [--ordered]
set -euo pipefail
build="build"
threads="1 2"
max="6 6 5"
shuffle=1
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build="$2"; shift ;;
    --threads) threads="$2"; shift ;;
    --max-tiles) max="$2"; shift ;;
    --ordered) shuffle=0 ;;
    *) echo "run_scaling.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
bin="$build/rodpile_bench"
cache="$build/bench-cache"
mkdir -p "$cache"
base="$cache/packing_l10_N6144.dump"
[ -s "$base" ] || "$bin" packing --l 10 --n 6144 --phi 0.42 --fire-steps 3000 --out "$base" >&2
small="$cache/packing_l10_N1000_cube.dump"
[ -s "$small" ] || "$bin" packing --l 10 --n 1000 --phi 0.42 --aspect 1 --fire-steps 3000 --out "$small" >&2
echo "# rodpile scaling, l = 10, phi = 0.42 ($(nproc) cores, load: $(cut -d' ' -f1-3 /proc/loadavg))"
read -r mx my mz <<< "$max"
for tiles in "0" "1 1 1" "2 2 2" "4 4 4" "$mx $my $mz"; do
  if [ "$tiles" = 0 ]; then f="$small"; steps=400
  elif [ "$tiles" = "1 1 1" ]; then f="$base"; steps=100
  else
    read -r kx ky kz <<< "$tiles"
    f="$cache/packing_l10_tile${kx}x${ky}x${kz}$([ "$shuffle" = 1 ] && echo _shuffled).dump"
    [ -s "$f" ] || "$bin" tile --in "$base" --kx "$kx" --ky "$ky" --kz "$kz" --shuffle "$shuffle" --out "$f" >&2
    n=$((6144 * kx * ky * kz))
    steps=$(( 2000000 / n > 10 ? 2000000 / n : 10 ))
  fi
  for t in $threads; do
    OMP_NUM_THREADS=$t "$bin" run --in "$f" --steps "$steps" --warmup 2 --threads "$t" --label scaling
  done
done
