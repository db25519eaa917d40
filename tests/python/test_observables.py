"""The paper's observables on a state, from Python, against independent numpy computations of
the same definitions (docs/analysis.md)."""
import numpy as np
import pytest

import rodpile
from conftest import TINY


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("obs") / "run"
    with rodpile.Job(TINY, d, threads=1) as job:
        job.run()
    return rodpile.Run(d)


def test_order_parameter_and_p_cos_theta(run):
    st = run.stage_state("settle")
    o = rodpile.orientation(st, bins=10)
    c = np.abs(st.axes[:, 2])
    assert o["order_parameter"] == pytest.approx(1 - 3 * np.mean(c ** 2), rel=1e-12)  # 1 - 3 <cos^2>
    hist, _ = np.histogram(np.minimum(c, 1 - 1e-15), bins=10, range=(0, 1))
    assert np.allclose(o["density"], hist / (len(c) / 10))  # normalised: integral over [0, 1] = 1
    assert o["density"].sum() / 10 == pytest.approx(1.0)
    z = st.positions[:, 2]
    top = rodpile.orientation(st, bins=10, z_lo=np.median(z))
    assert top["n"] == np.sum(z >= np.median(z))


def test_n_out_and_f(run):
    st = run.frames[-1]
    ref = run.stage_state("settle")
    y_lo, y_hi = ref.box["lo"][1], ref.box["hi"][1]
    o = rodpile.outside(st, y_lo, y_hi)
    y = st.positions[:, 1]
    n_out = int(np.sum((y < y_lo) | (y > y_hi)))
    assert o["n_out"] == n_out and o["f"] == pytest.approx(n_out / st.n)
    assert o["f"] == pytest.approx(run.stage("collapse")["f"], abs=1e-12)


def test_frame_analysis_matches_numpy(run):
    st = run.stage_state("settle")
    c = run.stage_contacts("settle")
    a = run.analyze(st, c, reference=None)
    ca = c.arrays()
    rr = ~ca["floor"]
    s = a["scalars"]
    assert s["N"] == st.n
    assert s["contacts_rod_rod"] == rr.sum() and s["contacts_floor"] == ca["floor"].sum()
    assert s["z_per_rod"] == pytest.approx(2 * rr.sum() / st.n)  # each rod-rod contact touches two rods
    assert s["sliding_fraction"] == pytest.approx(ca["sliding"][rr].mean())
    assert s["order_parameter"] == pytest.approx(1 - 3 * np.mean(st.axes[:, 2] ** 2))
    # contacts per rod versus height: every rod counted once over the bins
    prof = a["contacts"]
    assert np.nansum(prof["rods"]) == pytest.approx(st.n)
    assert set(a["pressure"]) >= {"sigma_zz", "weight_above", "units"}
    assert a["forces"]["units"]["fn_mean"]
    with pytest.raises(rodpile.InputError, match="unknown parameter 'frob'"):
        rodpile.analyze_frame(st, c, frob=1)


def test_local_strain_with_a_reference(run):
    ref = run.stage_state("settle")
    a = run.analyze(run.frames[-1], None, reference=ref)
    s = a["strain"]
    assert len(s["shear"]) == ref.n and s["n_valid"] > 0 and s["cutoff"] > 0
    # the reference against itself: no strain anywhere
    z = run.analyze(ref, None, reference=ref)["strain"]
    v = z["valid"].astype(bool)
    assert np.allclose(z["shear"][v], 0, atol=1e-9)


def test_analyze_run_writes_what_the_cli_writes(run, tmp_path):
    import os
    import subprocess

    from conftest import RODPILE
    assert rodpile.analyze_run(run.dir, out=str(tmp_path / "py"), plots=False, render=False) == 0
    subprocess.run([RODPILE, "analyze", run.dir, "--out", str(tmp_path / "cli"), "--no-plots", "--no-render",
                    "--no-movie", "--progress", "off"], check=True, stdout=subprocess.DEVNULL)
    for name in ["series.csv", "fout.csv", os.path.join("final", "orientation.csv"),
                 os.path.join("settled", "contacts_profile.csv")]:
        with open(tmp_path / "py" / name) as a, open(tmp_path / "cli" / name) as b:
            assert a.read() == b.read(), name
