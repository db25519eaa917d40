"""The run layer for the scripts: rodpile's own Python module (built by scripts/setup.sh into
build/python), so that the scripts read a summary.json by the rule every reader of the code base
follows (src/run/run_dir.hpp): a stage is the last *finished* entry of its name, the one whose
<stage>.dump lies in the run directory.

    from run_layer import rodpile, stages
    st = stages(summary)           # {name: entry} of the finished stages, by that rule
    write_overlaps(run_dir, dest)  # dest/overlaps.json: the largest overlap of each stage
    f_at(rows, t)                  # f at stage time t from collapse_nout.csv rows
    sweep_aggregate(exe, dirs, dest)  # `rodpile sweep --aggregate` over any run directories
"""
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _import():
    places = [os.environ.get("RODPILE_PYTHON")]
    if os.environ.get("RODPILE"):  # the module lies beside the executable of its build
        places.append(os.path.join(os.path.dirname(os.path.abspath(os.environ["RODPILE"])), "python"))
    places.append(os.path.join(_ROOT, "build", "python"))
    for p in places:
        if p and os.path.isfile(os.path.join(p, "rodpile", "__init__.py")):
            sys.path.insert(0, p)
            break
    try:
        import rodpile as module
    except ImportError as e:
        raise SystemExit(f"{e}: the scripts read runs through rodpile's Python module, built for Debian's "
                         "/usr/bin/python3 (run them with it); build it with "
                         "`bash scripts/setup.sh` (or set RODPILE_PYTHON to the folder holding rodpile/)")
    return module


rodpile = _import()


def stages(summary):
    """The finished stages of a summary, {name: entry}, each the last finished one of its name."""
    names = {x.get("name") for x in (summary or {}).get("stages", []) if isinstance(x, dict)}
    out = {}
    for n in names:
        e = rodpile.find_stage(summary, n) if n else None
        if e is not None:
            out[n] = e
    return out


def write_overlaps(run_dir, dest):
    """overlaps.json: the largest overlap (thermo.csv's max_overlap) in each stage of the run [d]."""
    path = os.path.join(run_dir, "thermo.csv")
    if not os.path.exists(path):
        return
    out = {}
    with open(path) as fh:
        for r in csv.DictReader(fh):
            try:
                out[r["stage"]] = max(out.get(r["stage"], 0.0), float(r["max_overlap"]))
            except (KeyError, ValueError):
                continue
    with open(os.path.join(dest, "overlaps.json"), "w") as fh:
        json.dump(out, fh, indent=2)


def f_at(rows, t):
    """f at stage time t: the last (stage_time, f) sample at or before it (a column at rest keeps
    its f); None before the first sample."""
    best = None
    for st, f in rows:
        if st <= t + 1e-6:
            best = f
    return best


def sweep_aggregate(exe, dirs, dest):
    """`rodpile sweep --aggregate` (f(mu), mu_c(l), compaction: src/sweep/aggregate.cpp, the one
    rule of the code base) over a temporary sweep layout whose runs/ link to the run directories
    `dirs`; its aggregate/ folder is copied to dest (replaced). Returns dest, or raises
    RuntimeError with the engine's message."""
    tmp = tempfile.mkdtemp(prefix="rodpile_aggregate_")
    try:
        os.makedirs(os.path.join(tmp, "runs"))
        for d in dirs:
            os.symlink(os.path.abspath(d), os.path.join(tmp, "runs", os.path.basename(os.path.normpath(d))))
        r = subprocess.run([exe, "sweep", "--aggregate", tmp], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(r.stderr.strip() or r.stdout.strip())
        shutil.rmtree(dest, ignore_errors=True)
        shutil.copytree(os.path.join(tmp, "aggregate"), dest)
        return dest
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
