"""docs/python.md's worked example (examples/python/collapse.py) runs at tiny size and draws f(t)."""
import os
import subprocess
import sys

import rodpile
from conftest import SRC


def test_the_worked_example_runs(tmp_path):
    out = tmp_path / "ex"
    r = subprocess.run([sys.executable, os.path.join(SRC, "examples", "python", "collapse.py"), "--out", str(out),
                        "--rods", "150", "--length", "2", "--phi0", "0.2", "--settle", "40", "--collapse", "30",
                        "--threads", "1"], capture_output=True, text=True, env=dict(os.environ))
    assert r.returncode == 0, r.stderr
    assert "settled: 150 rods" in r.stdout and "collapse: f = " in r.stdout
    assert os.path.getsize(out / "f_t.png") > 1000
    run = rodpile.Run(out)
    assert run.status == "done" and len(run.nout) >= 3
