#!/usr/bin/env bash
# `rodpile analyze` end to end: a tiny run (300 short rods, a few seconds on one core), its
# analysis with plots, snapshots and movie, a single state file, --average and the error cases.
# Usage: bash tests/cli/test_analyze.sh BUILD/rodpile SOURCE_DIR
set -euo pipefail
exe="$1"
src="$2"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
export OMP_NUM_THREADS=1

fail() {
  echo "FAIL: $*" >&2
  exit 1
}
nonempty() {
  for f in "$@"; do [ -s "$f" ] || fail "missing or empty: $f"; done
}

# Plots need Debian's matplotlib; without it the rest is still checked.
plots=()
have_plots=1
if ! /usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1; then
  echo "note: no /usr/bin/python3 with matplotlib; plots not checked"
  plots=(--no-plots)
  have_plots=0
fi

"$exe" analyze --help | grep -q -- "--average" || fail "analyze --help lacks --average"
"$exe" --help | grep -q "analyze" || fail "rodpile --help does not list analyze"

cat >"$tmp/tiny.toml" <<'EOF'
[run]
name = "tiny"
threads = 1
[system]
rods = 300
length = 3
aspect = 1
phi0 = 0.25
[settle]
t_max = 300
[collapse]
t_max = 200
[output]
dump_interval = 50
progress = "off"
EOF
run="$tmp/run"
"$exe" run "$tmp/tiny.toml" --out "$run" >/dev/null

# --- a run directory -------------------------------------------------------------------------
"$exe" analyze "$run" --progress plain "${plots[@]}" >"$tmp/analyze.out" 2>"$tmp/analyze.err" ||
  { cat "$tmp/analyze.out" "$tmp/analyze.err"; fail "analyze RUN_DIR"; }
a="$run/analysis"
nonempty "$a/meta.json" "$a/series.csv" "$a/fout.csv"
for fr in settled final; do
  nonempty "$a/$fr/summary.json" "$a/$fr/orientation.csv" "$a/$fr/contacts_profile.csv" \
    "$a/$fr/forces_profile.csv" "$a/$fr/pressure_profile.csv" "$a/$fr/sliding_z.csv" "$a/$fr/com.csv"
done
nonempty "$a/final/strain.csv"
nonempty "$a/render/settled_side.png" "$a/render/settled_oblique.png" "$a/render/final_side.png" \
  "$a/render/final_oblique.png" "$a/movie/frame_00000.png"
if command -v ffmpeg >/dev/null; then nonempty "$a/movie/movie.mp4"; fi
if [ "$have_plots" = 1 ]; then
  for p in fig4_fout fig6_orientation fig7_contacts fig9_forces fig10_strain fig11_com fig12_sliding; do
    nonempty "$a/plots/$p.png"
  done
fi
grep -q "frame 5 of 5" "$tmp/analyze.err" || fail "no 'frame k of n' progress in: $(cat "$tmp/analyze.err")"

# fout.csv's last f is the collapse stage's f of summary.json; the settled state has f = 0.
/usr/bin/python3 - "$run" <<'EOF' || fail "fout.csv / summary.json mismatch"
import csv, json, sys
run = sys.argv[1]
rows = list(csv.DictReader(open(f"{run}/analysis/fout.csv")))
summary = json.load(open(f"{run}/summary.json"))
f = [s for s in summary["stages"] if s["name"] == "collapse"][0]["f"]
assert len(rows) == 5, rows
assert float(rows[0]["f"]) == 0.0 and float(rows[0]["time"]) == 0.0, rows[0]
assert abs(float(rows[-1]["f"]) - f) < 1e-9, (rows[-1], f)
assert float(rows[-1]["time"]) == 200.0, rows[-1]
meta = json.load(open(f"{run}/analysis/meta.json"))
settle = [s for s in summary["stages"] if s["name"] == "settle"][0]
assert meta["z0"] == settle["floor_z"] and meta["phi0"] == settle["phi0"], meta
assert "contacts" in meta["analyze"]["settled"], meta["analyze"]
# The settled contacts, with their tangential springs, come from the stage's own contact dump.
assert meta["analyze"]["settled"]["contacts"] == "contact dump settle.contacts.dump", meta["analyze"]["settled"]
settled = json.load(open(f"{run}/analysis/settled/summary.json"))["scalars"]
assert abs(settled["phi"] - settle["phi_settled"]) < 1e-9, (settled["phi"], settle["phi_settled"])
EOF

# --- a single state file ---------------------------------------------------------------------
out1="$tmp/one"
"$exe" analyze "$run/final.dump" --out "$out1" --progress off "${plots[@]}" >"$tmp/one.out" 2>&1 ||
  { cat "$tmp/one.out"; fail "analyze STATE.dump"; }
nonempty "$out1/meta.json" "$out1/final/summary.json" "$out1/final/contacts_profile.csv" \
  "$out1/render/final_side.png"
grep -q "recomputed by the engine" "$out1/meta.json" || fail "single state: meta.json does not say the contacts were recomputed"
out2="$tmp/one_settled"
"$exe" analyze "$run/settle.dump" --out "$out2" --progress off --no-plots --no-render >"$tmp/two.out" 2>&1 ||
  { cat "$tmp/two.out"; fail "analyze settle.dump"; }
grep -q '"contact dump settle.contacts.dump"' "$out2/meta.json" ||
  fail "single state settle.dump: its contacts should come from settle.contacts.dump"
if [ "$have_plots" = 1 ]; then nonempty "$out1/plots/fig6_orientation.png" "$out1/plots/fig9_forces.png"; fi

# --- --average of two runs (here the same run twice: the average equals the run) ------------
"$exe" analyze --average "$run" "$run" --out "$tmp/avg" --progress off "${plots[@]}" >/dev/null 2>&1 ||
  fail "analyze --average"
nonempty "$tmp/avg/settled/summary.json" "$tmp/avg/settled/contacts_profile.csv"
if [ "$have_plots" = 1 ]; then nonempty "$tmp/avg/plots/fig7_contacts.png"; fi

# --- errors ----------------------------------------------------------------------------------
missing="$tmp/does-not-exist"
if "$exe" analyze "$missing" >"$tmp/err.out" 2>&1; then fail "analyze of a missing path succeeded"; fi
grep -q "$missing" "$tmp/err.out" || fail "error message does not name the path: $(cat "$tmp/err.out")"
mkdir -p "$tmp/empty"
if "$exe" analyze "$tmp/empty" >"$tmp/err2.out" 2>&1; then fail "analyze of a non-run directory succeeded"; fi
grep -q "not a run directory" "$tmp/err2.out" || fail "unclear message: $(cat "$tmp/err2.out")"

# A failing plot script is reported (non-zero exit) unless --keep-going.
if [ "$have_plots" = 1 ]; then
  # Every script of this directory fails at once (no matplotlib import), so this is quick.
  mkdir -p "$tmp/badscripts"
  cp "$src/scripts/plots/plotlib.py" "$src/scripts/plots/batch.py" "$tmp/badscripts/"
  for p in fig6_orientation fig7_contacts fig9_forces fig12_sliding; do
    printf 'import sys\nsys.exit("deliberate failure of %s")\n' "$p" >"$tmp/badscripts/$p.py"
  done
  if RODPILE_SCRIPTS="$tmp/badscripts" "$exe" analyze "$run/final.dump" --out "$tmp/bad" --no-render \
    --progress off >"$tmp/bad.out" 2>&1; then fail "a failing plot script did not fail analyze"; fi
  grep -q "deliberate failure of fig7_contacts" "$tmp/bad.out" ||
    fail "the script's stderr is not reported: $(cat "$tmp/bad.out")"
  RODPILE_SCRIPTS="$tmp/badscripts" "$exe" analyze "$run/final.dump" --out "$tmp/bad" --no-render \
    --progress off --keep-going >/dev/null 2>&1 || fail "--keep-going still failed"
fi
echo "test_analyze: OK"
