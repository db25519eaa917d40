#!/usr/bin/python3
"""Write docs/results.md from the run directories of scripts/central_result.sh (no physics here:
only the numbers the runs recorded in summary.json and collapse_nout.csv).

Usage: results_report.py OUT.md REDUCED_RUNS [PAPER_RUNS]
  REDUCED_RUNS  runs of examples/central/   (N = 1500-2000, a = 1)
  PAPER_RUNS    runs of examples/paper_a1/  (N = 6144, a = 1: the paper's size for Fig. 4)
The hand-written reading below the marker "## Reading" of an existing OUT.md is kept."""
import csv
import glob
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from run_layer import stages  # noqa: E402  (summary.json by the code base's one rule)

out = sys.argv[1]
sources = [("reduced", sys.argv[2], "examples/central")]
if len(sys.argv) > 3:
    sources.append(("paper", sys.argv[3], "examples/paper_a1"))

# The paper's statements (Figs. 2-4 and the text of the Results section): f = N_out/N against the
# threshold 0.3 that defines mu_c.
EXPECT = {
    "l0.1_mu0.1": ("collapses (f > 0.3)", lambda f: f > 0.3),
    "l0.1_mu1.0": ("collapses (f > 0.3)", lambda f: f > 0.3),
    "l40_mu0.1": ("stands (f < 0.3)", lambda f: f < 0.3),
    "l40_mu0.04": ("collapses (f > 0.3)", lambda f: f > 0.3),
}
F_TIMES = [100, 300, 1000, 1500, 2000, 2500, 3000]


def load(runs, name):
    p = os.path.join(runs, name, "summary.json")
    if not os.path.exists(p):
        return None
    with open(p) as fh:
        s = json.load(fh)
    st = stages(s)
    # /usr/bin/time -f %e of the whole run, or of its parts when it was stopped and resumed
    # (NAME.time.part1, NAME.time.part2, ...).
    parts = sorted(glob.glob(os.path.join(runs, name + ".time.part*"))) or [os.path.join(runs, name + ".time")]
    wall = 0.0
    for tf in parts:
        try:
            wall += float(open(tf).read().split()[-1])
        except (OSError, ValueError, IndexError):
            wall = None
            break
    if wall is None:
        wall = sum(x.get("wall_s", 0) for x in s.get("stages", []))
    return dict(cfg=s["config"], st=st, wall=wall, status=s.get("status"))


def f_at(runs, name, t):
    """f at collapse time t (time since the wall removal) from collapse_nout.csv; None past the end."""
    p = os.path.join(runs, name, "collapse_nout.csv")
    if not os.path.exists(p):
        return None
    best = None
    with open(p) as fh:
        for row in csv.DictReader(fh):
            if float(row["stage_time"]) <= t + 1e-9:
                best = (float(row["stage_time"]), float(row["f"]))
    return best[1] if best and abs(best[0] - t) < 1e-6 else None


def table(label, runs, exdir):
    size = "at the paper's size for its f(μ) scan (N = 6144, a = 1)" if label == "paper" else \
        "at reduced size (N = 1500-2000, a = 1)"
    L = [f"## The four cases {size}", "",
         f"Run directories: `{os.path.relpath(runs)}`; configs: `{exdir}/*.toml`.", "",
         "| case | ℓ | μ | N | box L_x × L_z | φ0 | φ settled (h_max) | settle at rest | collapse time | "
         "f = N_out/N | paper | agrees | wall time |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    done = {}
    for name, (want, ok_fn) in EXPECT.items():
        r = load(runs, name)
        if r is None:
            L.append(f"| {name} | – | – | – | – | – | – | – | – | not run | {want} | – | – |")
            continue
        c, st = r["cfg"], r["st"]
        sysc, der = c["system"], c.get("derived", {})
        col, se = st.get("collapse", {}), st.get("settle", {})
        f = col.get("f")
        if r["status"] != "done" or f is None:
            stage = next((x for x in ("collapse", "settle", "prepare") if x in st), "prepare")
            L.append(f"| {name} | {sysc['length']} | {c['contact']['mu']} | {sysc['rods']} | – | {sysc['phi0']:.3f} "
                     f"| – | – | – | running ({stage}) | {want} | – | – |")
            continue
        done[name] = True
        ok = "yes" if ok_fn(f) else "**NO**"
        tcol = col.get("end_time", 0) - se.get("end_time", 0)
        L.append(
            f"| {name} | {sysc['length']} | {c['contact']['mu']} | {sysc['rods']} | "
            f"{sysc['lx']:.1f} × {der.get('lz', sysc['lx'] * sysc.get('aspect', 1)):.1f} | {sysc['phi0']:.3f} | "
            f"{se.get('phi_settled', float('nan')):.3f} | {'yes' if se.get('at_rest') else 'no'} | {tcol:.0f} | "
            f"{f:.3f} | {want} | {ok} | {r['wall'] / 60:.1f} min |")
    longs = [n for n in ("l40_mu0.1", "l40_mu0.04") if n in done]
    if longs:
        L += ["", f"f(t) of the ℓ = 40 columns after the walls go (`collapse_nout.csv`; – = past the run's end):", "",
              "| t − t_wall | " + " | ".join(f"ℓ = 40, μ = {n.split('mu')[1]}" for n in longs) + " |",
              "|---|" + "---|" * len(longs)]
        for t in F_TIMES:
            vals = [f_at(runs, n, t) for n in longs]
            if all(v is None for v in vals):
                continue
            L.append(f"| {t} | " + " | ".join("–" if v is None else f"{v:.3f}" for v in vals) + " |")
    return L + [""]


lines = ["# The central result: near-spheres collapse, long rods stand", "",
         "Generated by `scripts/central_result.sh` (which calls `scripts/results_report.py`) from the",
         "runs' `summary.json` and `collapse_nout.csv`. Paper: near-spheres (ℓ = 0.1) collapse at every μ;",
         "ℓ = 40 columns stand at μ = 0.1 and collapse at μ = 0.04 (Figs. 2-4). The paper's f(μ) scan",
         "(Fig. 4) uses cubic columns, a = 1, and its smallest N is 6144.", "",
         "Commands: `bash scripts/central_result.sh` (reduced) and `bash scripts/central_result.sh --paper`",
         "(N = 6144), the four runs of each at once, one thread each, on the 2-core development machine.",
         "Wall times are from that machine while other work ran beside them, so they are upper bounds.", ""]
for label, runs, exdir in sources:
    lines += table(label, runs, exdir)
keep = ""
if os.path.exists(out):  # keep the hand-written reading below the tables
    old = open(out).read()
    k = old.find("\n## Reading")
    keep = old[k:] if k >= 0 else ""
with open(out, "w") as fh:
    fh.write("\n".join(lines) + keep)
