"""`cmake --install` puts the package where Debian's python finds it (PREFIX/lib/python3.X/
dist-packages) and the installed module imports and runs on its own."""
import os
import subprocess
import sys

import pytest


@pytest.mark.skipif(not os.environ.get("RODPILE_BINARY_DIR"), reason="needs the build directory")
def test_cmake_install_gives_an_importable_package(tmp_path):
    build = os.environ["RODPILE_BINARY_DIR"]
    subprocess.run(["cmake", "--install", build, "--prefix", str(tmp_path)], check=True, stdout=subprocess.DEVNULL)
    site = tmp_path / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "dist-packages"
    assert (site / "rodpile" / "__init__.py").exists()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(site)
    code = ("import rodpile; print(rodpile.__file__); "
            "c = rodpile.Config.from_dict({'system.rods': 100, 'system.length': 0}); print(c.to_dict()['system']['rods'])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == [str(site / "rodpile" / "__init__.py"), "100"]
