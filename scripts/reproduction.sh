#!/usr/bin/env bash
# The reduced-size reproduction report: docs/reproduction-reduced.md and docs/img/reproduction/*.png, the paper's
# Table 1 and Figs. 4, 5, 6, 7, 9, 11, 12 beside its numbers, from the reduced sweep
# (runs/sweep-reduced, `rodpile sweep examples/sweeps/reduced.toml`) and the single runs
# (runs/central, scripts/central_result.sh). It starts no simulation: it runs `rodpile analyze` and
# `rodpile sweep --aggregate` (seconds) into runs/reproduction/, reusing what is unchanged, and
# reports every missing or unfinished source as "not available yet".
# Usage: scripts/reproduction.sh [options of scripts/reproduction.py, see --help]
#        RODPILE=build-x/rodpile scripts/reproduction.sh     (default build/rodpile, built if absent)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
py=/usr/bin/python3  # Debian's, with matplotlib and numpy; the python3 on PATH may lack them
if ! "$py" -c 'import matplotlib, numpy' 2>/dev/null; then
  echo "reproduction: $py lacks matplotlib or numpy (apt-get install python3-matplotlib python3-numpy)" >&2
  exit 1
fi
if [ -n "${RODPILE:-}" ]; then
  rp="$RODPILE"
  [ -x "$rp" ] || { echo "reproduction: RODPILE=$rp is not an executable" >&2; exit 1; }
else
  rp="$here/build/rodpile"
  [ -x "$rp" ] || bash "$here/scripts/setup.sh" "$here/build"
fi
exec "$py" "$here/scripts/reproduction.py" --rodpile "$rp" "$@"
