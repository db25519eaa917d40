#!/usr/bin/env bash
# scripts/reproduction.py end to end on tiny inputs (about 10 s): with no sources at all every
# section says "not available yet"; with the tiny sweep (examples/sweeps/tiny.toml) and one tiny
# single run with trajectory contact dumps every section has its figure and numbers; a second
# invocation reuses the cached analysis and writes the same report; a sweep whose points have not
# run (--export) and an unfinished point are reported as missing, not a crash.
# Usage: bash tests/cli/test_reproduction.sh BUILD/rodpile SOURCE_DIR
set -euo pipefail
exe="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
src="$(cd "$2" && pwd)"
py=/usr/bin/python3
if ! "$py" -c 'import matplotlib, numpy' >/dev/null 2>&1; then
  echo "skip: $py lacks matplotlib or numpy"
  exit 0
fi
tmp="$(mktemp -d)"
trap '[ -n "${KEEP:-}" ] && echo "kept $tmp" || rm -rf "$tmp"' EXIT
export OMP_NUM_THREADS=1
export RODPILE_SCRIPTS="$src/scripts/plots"
cd "$tmp"

fail() {
  echo "FAIL: $*" >&2
  exit 1
}
ok() { echo "ok: $*"; }
report() {  # report OUT_DIR [extra options]: run the script with tmp paths for everything
  local out="$1"
  shift
  "$py" "$src/scripts/reproduction.py" --rodpile "$exe" --root "$tmp" --work "$tmp/work" \
    --out "$tmp/$out/reproduction.md" "$@" > "$tmp/$out.log" 2>&1 || fail "script failed: $(cat "$tmp/$out.log")"
}
sections=("## Data and its state" "## Sizes used" "## Table 1" "## Fig. 4" "## Fig. 5" "## Fig. 6" "## Fig. 7"
          "## Fig. 9" "## Fig. 11" "## Fig. 12" "## Differences from the paper" "## Wall times" "## Commands")
has_sections() {
  for s in "${sections[@]}"; do grep -qF "$s" "$1" || fail "$1 lacks section '$s'"; done
}

# ---- nothing there yet
report none --sweep "$tmp/no-sweep" --central "$tmp/no-central"
md=none/reproduction.md
has_sections "$md"
for s in "## Table 1" "## Fig. 4" "## Fig. 5" "## Fig. 6" "## Fig. 7" "## Fig. 9" "## Fig. 11" "## Fig. 12"; do
  awk -v s="$s" 'index($0, s) == 1 {f = 1; next} /^## / {f = 0} f' "$md" | grep -qi "not available yet" ||
    fail "section '$s' does not say 'not available yet' without data"
done
if ls none/img/reproduction/*.png >/dev/null 2>&1; then fail "figures drawn without data"; fi
ok "no sources: every section present, each says 'not available yet'"

# ---- tiny sweep (l = 2, mu 0.05 and 0.5, 3 seeds) and one tiny single run with contact dumps
"$exe" sweep "$src/examples/sweeps/tiny.toml" --out sw --jobs 2 --threads 1 --progress off > sweep.log 2>&1 ||
  fail "tiny sweep: $(tail -5 sweep.log)"
cat > single.toml <<'EOF'
[run]
seed = 4
[system]
rods = 150
length = 2.0
aspect = 1.0
phi0 = 0.2
[settle]
t_max = 100.0
[collapse]
t_max = 60.0
nout_interval = 10.0
[output]
dump_interval = 10.0
contacts = true
thermo_interval = 10.0
checkpoint_interval = 0.0
EOF
mkdir -p central
"$exe" run single.toml --out central/l2_mu0.1 --threads 1 --progress off > run.log 2>&1 || fail "single run: $(tail -5 run.log)"
ok "tiny inputs made"

opts=(--sweep "$tmp/sw" --central "$tmp/central" --profile-mu 0.05 --collapse-l 2)
report full "${opts[@]}"
md=full/reproduction.md
has_sections "$md"
for f in fig4_f_vs_mu fig5_mu_c fig6_orientation fig7_contacts fig9_forces fig11_com_strain fig12_sliding; do
  [ -s "full/img/reproduction/$f.png" ] || fail "no $f.png"
  grep -qF "](img/reproduction/$f.png)" "$md" || fail "$md does not link $f.png"
done
grep -q "| sweep | 2 | 0.2 | 3 | " "$md" || fail "Table 1 lacks the sweep row (l = 2, mu = 0.05, 3 runs)"
grep -q "3 of 3 pooled states use the runner's \`settle.contacts.dump\`" "$md" ||
  fail "settled contacts did not come from settle.contacts.dump"
grep -q "| \`l2_mu0.1\` | 0.1 | " "$md" || fail "Fig. 11/12 table lacks the single run"
grep -q "| sweep \`sw\` | 6 | 6 " "$md" || fail "data status does not count 6 finished points"
ok "full report: every figure drawn and linked, tables filled"

# ---- re-run: cached analysis, same report
stamps1=$(cat work/*/reproduction-stamp.json work/*/*/reproduction-stamp.json | md5sum)
cp "$md" first.md
report full "${opts[@]}"
cmp -s first.md "$md" || fail "second run wrote a different report: $(diff first.md "$md" | head -20)"
stamps2=$(cat work/*/reproduction-stamp.json work/*/*/reproduction-stamp.json | md5sum)
[ "$stamps1" = "$stamps2" ] || fail "second run redid cached analysis"
ok "idempotent: same report, analysis reused"

# ---- an unfinished point and a sweep that has not run
cp -r sw sw_part
mv sw_part/runs/mu0.05_seed1/summary.json sw_part/runs/mu0.05_seed1/summary.json.off
report part --sweep "$tmp/sw_part" --central "$tmp/no-central" --profile-mu 0.05 --collapse-l 2
md=part/reproduction.md
has_sections "$md"
grep -q "5 (ℓ = 2: 5/6" "$md" || fail "unfinished point not counted: $(grep -F 'sweep `' "$md")"
grep -q "not finished" "$md" || fail "the partial sweep is not called unfinished"
grep -q "2 of 3 settled states at μ = 0.05 available" "$md" || fail "missing settled state not reported"
"$exe" sweep "$src/examples/sweeps/tiny.toml" --out sw_new --export parallel > export.log 2>&1 ||
  fail "export: $(cat export.log)"
report new --sweep "$tmp/sw_new" --central "$tmp/no-central"
md=new/reproduction.md
has_sections "$md"
grep -q "Not available yet: no sweep run has finished its collapse" "$md" || fail "unrun sweep: Fig. 4 not 'not available'"
ok "partial and unrun sources are reported as missing"
