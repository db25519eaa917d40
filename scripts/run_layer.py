"""The run layer for the scripts: rodpile's own Python module (built by scripts/setup.sh into
build/python), so that the scripts read a summary.json by the rule every reader of the code base
follows (src/run/run_dir.hpp): a stage is the last *finished* entry of its name, the one whose
<stage>.dump lies in the run directory.

    from run_layer import rodpile, stages
    st = stages(summary)           # {name: entry} of the finished stages, by that rule
"""
import os
import sys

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
