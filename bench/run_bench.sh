#!/usr/bin/env bash
# Whole-run benchmark of rodpile, side by side with LAMMPS on the same states (docs/performance.md).
#
# Usage: bench/run_bench.sh [--quick] [--build DIR] [--cases "0 10 20 40"] [--sizes "6144 18432"]
#                           [--threads "1 2"] [--no-lammps] [--repeat R] [--steps S] [--lammps-scale K]
#                           [--rounds M] [--ranks "1 2"]
#   --quick     tiny packings and few steps (seconds): the CTest smoke test (label "bench")
#   --build     build directory holding rodpile_bench (default: build); packings are cached as
#               dumps under DIR/bench-cache/ (generated + minimised once)
#   --repeat    run every rodpile case R times (timings on a shared machine are noisy)
#   --lammps-only  only the LAMMPS comparison (with its paired rodpile runs)
#   --steps     timed rodpile steps of every case (default: 400 for l = 0, 200 for l = 10, else 100)
#   --lammps-scale  LAMMPS steps times K (default 1: 200 for spheres, 40 for l = 10, else 20);
#               longer LAMMPS runs weigh its setup less (docs/performance.md used K = 5)
#   --rounds    repeat each LAMMPS comparison M times (rodpile, LAMMPS, rodpile per round) and
#               report the median of the rounds' ratios with their range (default 1): a shared
#               VM's speed drifts by tens of per cent within minutes
#   --ranks     the core counts of the LAMMPS comparison (default "1"): for each R, LAMMPS on R
#               MPI ranks (mpirun -np R) against rodpile on R threads, a ratio per R ("1 2": per
#               core and for the whole 2-core machine); R at most the number of cores (mpirun
#               refuses more: the round then prints FAILED with mpirun's message)
# Needs: cmake --build DIR --target rodpile_bench; LAMMPS (Debian package lammps, binary lmp)
# for the comparison (skipped with a note when absent).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="build"
quick=0
lammps=1
cases="0 10 20 40"
sizes="6144 18432"
threads="1 2"
repeat=1
lammps_only=0
steps_all=""
lscale=1
rounds=1
ranks="1"
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) quick=1 ;;
    --build) build="$2"; shift ;;
    --cases) cases="$2"; shift ;;
    --sizes) sizes="$2"; shift ;;
    --threads) threads="$2"; shift ;;
    --no-lammps) lammps=0 ;;
    --lammps-only) lammps_only=1 ;;
    --repeat) repeat="$2"; shift ;;
    --steps) steps_all="$2"; shift ;;
    --lammps-scale) lscale="$2"; shift ;;
    --rounds) rounds="$2"; shift ;;
    --ranks) ranks="$2"; shift ;;
    *) echo "run_bench.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
is_positive_int() { case "$1" in '' | *[!0-9]* | 0*) return 1 ;; esac; }
is_positive_int "$rounds" || {
  echo "run_bench.sh: --rounds must be a positive integer (1, 2, ...), got '$rounds'" >&2; exit 2; }
read -ra rank_list <<< "$ranks"  # words only: no glob expansion of the user's text
bad_ranks() { echo "run_bench.sh: --ranks takes positive integers (\"1 2\"), got '$ranks'" >&2; exit 2; }
[ "${#rank_list[@]}" -gt 0 ] || bad_ranks
multi_rank=0
for r in "${rank_list[@]}"; do
  is_positive_int "$r" || bad_ranks
  [ "$r" = 1 ] || multi_rank=1
done
bin="$build/rodpile_bench"
[ -x "$bin" ] || { echo "run_bench.sh: $bin not found (cmake --build $build --target rodpile_bench)" >&2; exit 2; }
lmp=""
for c in lmp lmp_serial; do command -v "$c" >/dev/null 2>&1 && { lmp="$c"; break; }; done
# More than one rank needs an MPI build of LAMMPS and Open MPI's mpirun: checked before any run.
if [ "$lammps" = 1 ] && [ -n "$lmp" ] && [ "$multi_rank" = 1 ]; then
  if [ "$lmp" = lmp_serial ]; then
    echo "run_bench.sh: --ranks '$ranks' needs an MPI build of LAMMPS (lmp); only lmp_serial is on PATH" >&2
    exit 2
  fi
  command -v mpirun >/dev/null 2>&1 || {
    echo "run_bench.sh: --ranks '$ranks' needs Open MPI's mpirun (apt-get install openmpi-bin), which is not on PATH" >&2
    exit 2
  }
fi
cache="$build/bench-cache"
mkdir -p "$cache"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# Packing density per rod length: the paper's phi0 just below jamming (Table I); spheres 0.55.
phi_of() { case "$1" in 0) echo 0.55 ;; 10) echo 0.42 ;; 20) echo 0.23 ;; 40) echo 0.10 ;; *) echo 0.2 ;; esac; }

if [ "$quick" = 1 ]; then
  cases="0 10"; sizes="small"; threads="1 2"; fire=200; steps=20; lsteps=5; aspect=1
else
  fire=3000; aspect=3
fi

# Packing of (l, N): minimised once and cached. N = 18432 is the N = 6144 packing repeated 3
# times along z (same density and local structure; an lx x lx x 9 lx box).
packing() {
  local l="$1" n="$2" f
  if [ "$n" = small ]; then
    f="$cache/quick_l${l}.dump"
    local nq; nq=$([ "$l" = 0 ] && echo 500 || echo 700)
    [ -s "$f" ] || "$bin" packing --l "$l" --n "$nq" --phi 0.3 --aspect 1 --fire-steps $fire --out "$f" >&2
  elif [ "$n" = 18432 ]; then
    f="$cache/packing_l${l}_N18432.dump"
    [ -s "$f" ] || "$bin" tile --in "$(packing "$l" 6144)" --kx 1 --ky 1 --kz 3 --out "$f" >&2
  else
    f="$cache/packing_l${l}_N${n}.dump"
    [ -s "$f" ] || "$bin" packing --l "$l" --n "$n" --phi "$(phi_of "$l")" --aspect $aspect --fire-steps $fire \
      --out "$f" >&2
  fi
  echo "$f"
}

steps_of() {  # timed steps: a few seconds per case on one core
  [ "$quick" = 1 ] && { echo $steps; return; }
  [ -n "$steps_all" ] && { echo "$steps_all"; return; }
  case "$1" in 0) echo 400 ;; 10) echo 200 ;; *) echo 100 ;; esac
}

echo "# rodpile whole-run benchmark ($(nproc) cores, load: $(cut -d' ' -f1-3 /proc/loadavg)); git $(git -C "$here/.." rev-parse --short HEAD 2>/dev/null || echo '?')"
results="$work/results.txt"
: > "$results"
for l in $cases; do
  [ "$lammps_only" = 1 ] && break
  for n in $sizes; do
    f="$(packing "$l" "$n")"
    for t in $threads; do
      for r in $(seq "$repeat"); do
        line=$(OMP_NUM_THREADS=$t "$bin" run --in "$f" --steps "$(steps_of "$l")" --threads "$t" --label "rodpile")
        echo "$line"
        echo "$line" >> "$results"
      done
    done
  done
done

# LAMMPS on the same states (N = 6144, or the quick packings), on each --ranks count of MPI ranks.
if [ "$lammps" = 1 ] && [ -z "$lmp" ]; then
  echo "# LAMMPS not found (apt-get install lammps): comparison skipped"
elif [ "$lammps" = 1 ]; then
  lsize=6144
  [ "$quick" = 1 ] && lsize=small
  # The law of rodpile's defaults (src/physics/contact_law.hpp): kn 1, kt 2/7, cn = ct = 0.5, mu 0.1.
  common=(-var dt 0.01 -var skin 0.4 -var kn 1.0 -var kt 0.2857142857142857 -var mu 0.1)
  for l in $cases; do
    f="$(packing "$l" "$lsize")"
    if [ "$l" = 0 ]; then styles="sphere"; else styles="body multisphere"; fi
    for s in $styles; do
      "$bin" lammps-data --in "$f" --style "$s" --out "$work/data.$s" > "$work/ld.txt"
      per=$(sed -n 's/.*spheres_per_rod=\([0-9]*\).*/\1/p' "$work/ld.txt")
      if [ "$quick" = 1 ]; then ls=$lsteps; else
        case "$s$l" in sphere*) ls=200 ;; body10|multisphere10) ls=40 ;; *) ls=20 ;; esac
        ls=$((ls * lscale))
      fi
      case "$s" in
        sphere) in="$here/lammps/in.spheres"; extra=(-var gn 1.0 -var gt 1.0) ;;
        body) in="$here/lammps/in.body"; extra=(-var cn 0.5 -var ct 0.5) ;;
        multisphere) in="$here/lammps/in.multisphere"
          extra=(-var gn 1.0 -var gt 1.0 -var commcut "$(awk -v l="$l" 'BEGIN{print l + 4}')") ;;
      esac
      # rodpile on the same state right before and after LAMMPS (paired: the load of a shared
      # machine drifts over minutes); a round's ratio uses the mean of the two.
      rate_of() { sed -n 's/.* rod_steps_per_s=\([^ ]*\).*/\1/p' <<< "$1"; }
      pair_run() {  # on $1 threads
        OMP_NUM_THREADS=$1 "$bin" run --in "$f" --steps "$(steps_of "$l")" --threads "$1" --label "paired-$s"
      }
      for nr in "${rank_list[@]}"; do
        log="$work/log.$s.$l.$nr"
        launch=("$lmp")
        # One rank runs lmp itself; more go through Open MPI's mpirun (root needs its consent).
        if [ "$nr" != 1 ]; then
          launch=(mpirun -np "$nr")
          [ "$(id -u)" = 0 ] && launch+=(--allow-run-as-root)
          launch+=("$lmp")
        fi
        for round in $(seq "$rounds"); do
          p1=$(pair_run "$nr"); echo "$p1"; echo "$p1" >> "$results"
          if timeout 900 "${launch[@]}" -in "$in" -log "$log" -screen none -var data "$work/data.$s" \
            -var nsteps "$ls" "${common[@]}" "${extra[@]}" >/dev/null 2>"$log.err"; then
            loop=$(sed -n 's/^Loop time of \([0-9.e+-]*\) on.*/\1/p' "$log" | tail -1)
            natoms=$(sed -n 's/^Loop time of .* with \([0-9]*\) atoms.*/\1/p' "$log" | tail -1)
            nrod=$((natoms / per))
            pairpct=$(awk '/^Pair  *\|/{print $NF}' "$log" | tail -1)
            rps=$(awk -v n="$nrod" -v s="$ls" -v t="$loop" 'BEGIN{printf "%.4g", n*s/t}')
            line="LAMMPS label=lammps-$s l=$l N=$nrod spheres=$natoms ranks=$nr steps=$ls loop_s=$loop rod_steps_per_s=$rps pair_pct=${pairpct:-?}"
          else
            rps=""
            line="LAMMPS label=lammps-$s l=$l ranks=$nr FAILED (see $({ tail -3 "$log" 2>/dev/null || tail -3 "$log.err" 2>/dev/null || true; } | tr '\n' ' '))"
          fi
          echo "$line"
          echo "$line" >> "$results"
          p2=$(pair_run "$nr"); echo "$p2"; echo "$p2" >> "$results"
          if [ -n "$rps" ]; then
            awk -v l="$l" -v s="$s" -v r="$round" -v c="$nr" -v a="$(rate_of "$p1")" -v b="$(rate_of "$p2")" -v x="$rps" \
              'BEGIN{m = (a + b) / 2; printf "ROUND l=%s vs=lammps-%s cores=%s round=%s rodpile=%.4g lammps=%.4g ratio=%.3f\n", l, s, c, r, m, x, m / x}' \
              | tee -a "$results"
          fi
        done
      done
    done
  done
  # Ratios: rodpile on R threads (mean of the runs just before and after) over LAMMPS on R ranks;
  # with several rounds the median round (and the range of the rounds' ratios).
  echo "# ratio = rodpile rod-steps/s (R threads, paired runs on the same state) / LAMMPS rod-steps/s (R ranks), R = cores"
  awk '
    function val(k,   i, a) { for (i = 1; i <= NF; ++i) { split($i, a, "="); if (a[1] == k) return a[2] } return "" }
    function median(v, n,   i, j, t) {  # sorts v[1..n] in place
      for (i = 2; i <= n; ++i) { t = v[i]; for (j = i - 1; j >= 1 && v[j] > t; --j) v[j + 1] = v[j]; v[j + 1] = t }
      return n % 2 ? v[(n + 1) / 2] : (v[n / 2] + v[n / 2 + 1]) / 2
    }
    /^ROUND/ { k = val("l") SUBSEP val("vs") SUBSEP val("cores"); if (!(k in cnt)) order[++nk] = k; c = ++cnt[k]
               ratio[k, c] = val("ratio") + 0; rod[k, c] = val("rodpile") + 0; lmp[k, c] = val("lammps") + 0 }
    END { for (q = 1; q <= nk; ++q) { k = order[q]; n = cnt[k]; split(k, kk, SUBSEP)
            for (i = 1; i <= n; ++i) { a[i] = ratio[k, i]; b[i] = rod[k, i]; c2[i] = lmp[k, i] }
            r = median(a, n); lo = a[1]; hi = a[n]
            printf "RATIO l=%s vs=%s cores=%s rodpile=%.4g lammps=%.4g ratio=%.3g", kk[1], kk[2], kk[3], median(b, n), median(c2, n), r
            if (n > 1) printf " rounds=%d range=%.3g-%.3g", n, lo, hi
            printf "\n" } }
' "$results"
fi
