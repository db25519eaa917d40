#!/usr/bin/env bash
# The paper's central result: near-spheres (l = 0.1) collapse at mu = 0.1 and mu = 1; l = 40
# columns stand at mu = 0.1 and collapse at mu = 0.04. Runs the four cases (all at once, one
# thread each; finished runs are kept, interrupted ones resumed), then writes docs/results.md from
# the summaries of both sizes.
# Usage: scripts/central_result.sh [--paper] [RUNS_DIR]
#   default  examples/central/*  (N = 1500-2000, a = 1; ~30 min)      -> runs/central
#   --paper  examples/paper_a1/* (N = 6144, a = 1, the paper's size of its f(mu) scan; l = 40 takes
#            1-2 h per run on one core)                                 -> runs/paper_a1
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
set_name="central"
if [ "${1:-}" = "--paper" ]; then
  set_name="paper_a1"
  shift
fi
runs="${1:-$here/runs/$set_name}"
rp="$here/build/rodpile"
[ -x "$rp" ] || bash "$here/scripts/setup.sh" "$here/build"
mkdir -p "$runs"
cases=(l0.1_mu0.1 l0.1_mu1.0 l40_mu0.1 l40_mu0.04)
run_case() {
  local name="$1"
  if [ -f "$runs/$name/summary.json" ] && grep -q '"status": "done"' "$runs/$name/summary.json"; then return 0; fi
  if [ -f "$runs/$name/checkpoint.bin" ]; then
    /usr/bin/time -f "%e" -o "$runs/$name.time" "$rp" run --resume "$runs/$name" --threads 1 --progress plain \
      >"$runs/$name.log" 2>&1
  else
    /usr/bin/time -f "%e" -o "$runs/$name.time" "$rp" run "$here/examples/$set_name/$name.toml" --out "$runs/$name" \
      --threads 1 --progress plain >"$runs/$name.log" 2>&1
  fi
}
for c in "${cases[@]}"; do run_case "$c" & done
wait
/usr/bin/python3 "$here/scripts/results_report.py" "$here/docs/results.md" "$here/runs/central" "$here/runs/paper_a1"
echo "wrote $here/docs/results.md"
