"""Shared fixtures of the Python interface's tests: the CLI binary, the tiny column config, and
one reference run made by the CLI (`rodpile run`) that the Python-driven runs must equal."""
import os
import subprocess

import pytest

SRC = os.environ.get("RODPILE_SOURCE_DIR", os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
RODPILE = os.environ.get("RODPILE", os.path.join(SRC, "build", "rodpile"))
TINY = os.path.join(SRC, "tests", "data", "tiny.toml")


def thermo_physics(path):
    """thermo.csv without its wall-clock column (the rest is bitwise reproducible)."""
    with open(path) as fh:
        lines = fh.read().splitlines()
    k = lines[0].split(",").index("wall_s")
    return [",".join(f for i, f in enumerate(l.split(",")) if i != k) for l in lines]


def same_files(a, b):
    for f in ["prepare.dump", "settle.dump", "final.dump", "collapse_nout.csv", "settle.contacts.dump"]:
        with open(os.path.join(a, f), "rb") as fa, open(os.path.join(b, f), "rb") as fb:
            assert fa.read() == fb.read(), f"{f} differs between {a} and {b}"
    assert thermo_physics(os.path.join(a, "thermo.csv")) == thermo_physics(os.path.join(b, "thermo.csv"))


@pytest.fixture(scope="session")
def cli_run(tmp_path_factory):
    """The tiny column run by the CLI, on 1 thread."""
    d = str(tmp_path_factory.mktemp("cli") / "run")
    subprocess.run([RODPILE, "run", TINY, "--out", d, "--threads", "1", "--progress", "off"], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return d
