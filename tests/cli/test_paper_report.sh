#!/usr/bin/env bash
# scripts/paper_report.py (scripts/paper_campaign.py report) end to end: tiny runs harvested as
# points of every group, then their run directories moved away; the report, from results/ alone,
# gives every section its table and its figure (drawn by scripts/plots/), and each figure is linked.
# Usage: bash tests/cli/test_paper_report.sh BUILD/rodpile SOURCE_DIR
set -euo pipefail
exe="$1"
src="$2"
tmp="$(mktemp -d)"
trap '[ -n "${KEEP:-}" ] && echo "kept $tmp" || rm -rf "$tmp"' EXIT
export OMP_NUM_THREADS=1
export RODPILE="$exe"
py=/usr/bin/python3
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
cat >"$tmp/points.json" <<JSON
[{"id": "tiny", "group": "scan", "config": "$src/tests/data/tiny.toml",
  "sets": ["settle.t_max=200", "collapse.t_max=100"], "cpu_h": 0.01}]
JSON
camp=("$py" "$src/scripts/paper_campaign.py")
# Every section of the report draws its figure and table from committed files alone: tiny runs
# harvested as points of each group (Table 1, Figs. 2/3, 10, 11), then the run directories
# deleted (the report reads results/ only). Figs. 2/3 and 11 look at t = 1000, a frame analyze
# names when the collapse reaches t = 2000: one such run (at dt = 0.04, a quarter of the steps)
# serves both; Table 1 and Fig. 10 reuse the short scan run. (harvest takes any finished run
# directory of a point's id.)
if "$py" -c 'import matplotlib, numpy' >/dev/null 2>&1; then
  "$py" - "$tmp/points.json" "$tmp/points3.json" <<'PY'
import json, sys
base = json.load(open(sys.argv[1]))[0]
long = ["settle.t_max=200", "collapse.t_max=2000", "output.dump_interval=100", "integration.dt=0.04"]
pts = [dict(base, id=f"tiny_{g}", group=g, sets=long if g in ("fig23", "fig11") else base["sets"])
       for g in ("scan", "table1", "fig23", "fig10", "fig11")]
json.dump(pts, open(sys.argv[2], "w"))
PY
  opts3=(--points "$tmp/points3.json" --runs "$tmp/runs" --results "$tmp/results")
  "${camp[@]}" run "${opts3[@]}" --group scan --group fig23 >"$tmp/run6.out" 2>&1
  grep -q "tiny_fig23: done, harvested" "$tmp/run6.out" && grep -q "tiny_scan: done, harvested" "$tmp/run6.out" ||
    fail "the tiny runs failed: $(cat "$tmp/run6.out")"
  cp -r "$tmp/runs/tiny_fig23" "$tmp/runs/tiny_fig11"
  cp -r "$tmp/runs/tiny_scan" "$tmp/runs/tiny_table1"
  cp -r "$tmp/runs/tiny_scan" "$tmp/runs/tiny_fig10"
  "${camp[@]}" harvest tiny_table1 tiny_fig10 tiny_fig11 "${opts3[@]}" >/dev/null
  [ -s "$tmp/results/tiny_fig11/analysis/final/com.csv" ] || fail "a fig11 point keeps no com.csv"
  [ ! -e "$tmp/results/tiny_table1/analysis/final/com.csv" ] || fail "a table1 point keeps per-rod files"
  [ -s "$tmp/results/tiny_fig23/analysis/render/t001000_side.png" ] || fail "no render at t = 1000 for fig23"
  [ ! -e "$tmp/results/tiny_scan/analysis/render" ] && [ ! -e "$tmp/results/tiny_scan/analysis/plots" ] ||
    fail "a scan point keeps its pictures"
  [ -s "$tmp/results/tiny_fig11/analysis/t001000/com.csv" ] || fail "a fig11 point keeps no com.csv at t = 1000"
  mv "$tmp/runs" "$tmp/runs.away"
  "${camp[@]}" report "${opts3[@]}" >/dev/null 2>"$tmp/report.err" || fail "report failed: $(cat "$tmp/report.err")"
  for png in fig2_3_fout fig6 fig7 fig9 fig10 fig11 fig12; do
    [ -s "$tmp/results/figs/$png.png" ] || fail "report drew no figs/$png.png: $(cat "$tmp/report.err")"
    grep -q "(figs/$png.png)" "$tmp/results/report.md" || fail "report.md does not show figs/$png.png"
  done
  grep -q "| 2 | 0.20 |" "$tmp/results/report.md" || fail "no row of the settled columns' table"
  grep -q "^Settled columns (the paper's (A)): μ = .*: φ_f = 0\.[0-9]*, compaction" "$tmp/results/report.md" ||
    fail "the Figs. 2/3 section does not give the settled columns"
  ! grep -q "Not available yet" "$tmp/results/report.md" || fail "a section is empty: $(grep "Not available" "$tmp/results/report.md")"
  grep -q "^| [0-9.]* | tiny_fig11 | [0-9.]* | " "$tmp/results/report.md" &&
    grep -q "^| [0-9.]* | tiny_fig23 (Figs. 2/3) | " "$tmp/results/report.md" ||
    fail "the Fig. 11 section has no table of how the rods moved (com_motion)"
  grep -q "^## Figs. 4 and 5" "$tmp/results/report.md" && grep -q "(scan/sweep_fig4.png)" "$tmp/results/report.md" ||
    fail "the report has no scan section"
  # A figure is drawn again only when what its script reads changed (figs/inputs.json keys each PNG
  # by the SHA-256 of its inputs): nothing changed, nothing is redrawn; a new file among
  # tiny_fig10's analysis files redraws Fig. 10 alone; a PNG the report does not show is removed.
  for png in fig2_3_fout fig6 fig7 fig9 fig10 fig11 fig12; do
    grep -q "\"$png.png\": \"[0-9a-f]\{64\}\"" "$tmp/results/figs/inputs.json" || fail "figs/inputs.json has no key for $png"
  done
  touch "$tmp/mark"
  : >"$tmp/results/figs/stale.png"
  "${camp[@]}" report "${opts3[@]}" >/dev/null 2>"$tmp/report.err" || fail "report failed: $(cat "$tmp/report.err")"
  redrawn=$(find "$tmp/results/figs" -name '*.png' -newer "$tmp/mark" | xargs -r -n1 basename)
  [ -z "$redrawn" ] || fail "figures redrawn with their inputs unchanged: $redrawn"
  [ ! -e "$tmp/results/figs/stale.png" ] || fail "a figure the report does not show is kept"
  echo "a new input" >"$tmp/results/tiny_fig10/analysis/note.txt"
  touch "$tmp/mark"
  "${camp[@]}" report "${opts3[@]}" >/dev/null 2>"$tmp/report.err" || fail "report failed: $(cat "$tmp/report.err")"
  redrawn=$(find "$tmp/results/figs" -name '*.png' -newer "$tmp/mark" | xargs -r -n1 basename)
  [ "$redrawn" = "fig10.png" ] || fail "a changed input of Fig. 10 redrew: '${redrawn}', not fig10.png alone"
  # A point resumed under a second build is flagged (†) in the status table, unless
  # results/engines.json declares the two builds equivalent (then joined by ≡, no flag).
  "$py" - "$tmp/results/tiny_table1/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
s["engines"] = [s["git"], "fffffff"]
json.dump(s, open(sys.argv[1], "w"))
PY
  "${camp[@]}" report "${opts3[@]}" >/dev/null 2>"$tmp/report.err" || fail "report failed: $(cat "$tmp/report.err")"
  grep -q "^| tiny_table1 | done | .*, fffffff † |" "$tmp/results/report.md" ||
    fail "a point of two engines is not flagged: $(grep '^| tiny_table1 ' "$tmp/results/report.md")"
  git_hash=$("$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))["git"])' "$tmp/results/tiny_table1/summary.json")
  printf '{"equivalent": [{"engines": ["%s", "fffffff"], "why": "test"}]}\n' "$git_hash" >"$tmp/results/engines.json"
  "${camp[@]}" report "${opts3[@]}" >/dev/null 2>"$tmp/report.err" || fail "report failed: $(cat "$tmp/report.err")"
  grep -q "^| tiny_table1 | done | .* ≡ fffffff |" "$tmp/results/report.md" ||
    fail "declared-equivalent engines are still flagged: $(grep '^| tiny_table1 ' "$tmp/results/report.md")"
  # A point started from another's end (campaign_point.json's branched_from) names it, counts the
  # parent's engine among its own (here an undeclared one: †) and says so in its figure's section.
  "$py" - "$tmp/results/tiny_fig10/campaign_point.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
r["branched_from"] = {"point": "tiny_table1", "engines": ["eeeeeee"], "sets": []}
json.dump(r, open(sys.argv[1], "w"))
PY
  "${camp[@]}" report "${opts3[@]}" >/dev/null 2>"$tmp/report.err" || fail "report failed: $(cat "$tmp/report.err")"
  grep -q "^| tiny_fig10 | done | .*eeeeeee, .* † | .* (from tiny_table1's end) |" "$tmp/results/report.md" ||
    fail "a branched point's row lacks its parent: $(grep '^| tiny_fig10 ' "$tmp/results/report.md")"
  grep -q "^Its prepare and settle are tiny_table1's" "$tmp/results/report.md" ||
    fail "the Fig. 10 section does not say where the point branched from"
  # --doc PATH: the page with links relative to its own folder, each resolving, then the quick
  # reduced-size report as its second section.
  mkdir -p "$tmp/docs"
  "${camp[@]}" report "${opts3[@]}" --doc "$tmp/docs/reproduction.md" >/dev/null 2>"$tmp/report.err" ||
    fail "report --doc failed: $(cat "$tmp/report.err")"
  links=$(grep -o '](\.\./results/[^)]*)' "$tmp/docs/reproduction.md" | sed 's/^](//; s/)$//')
  [ -n "$links" ] || fail "docs page has no links into results/"
  for l in $links; do [ -s "$tmp/docs/$l" ] || fail "docs page links a missing file: $l"; done
  grep -q "^# Second section: the quick report at reduced size" "$tmp/docs/reproduction.md" ||
    fail "docs page lacks the reduced-size section"
else
  echo "skip: $py lacks matplotlib or numpy"
fi
echo "ok"
