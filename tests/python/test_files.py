"""Reading every kind of file rodpile writes: frame and stage dumps (plain and gzip), contact
dumps, checkpoints, summary.json, thermo.csv, collapse_nout.csv, config.toml; Run() over a run
directory; one summary reader rule (a run that repeats a stage name)."""
import gzip
import json
import os

import numpy as np
import pytest

import rodpile
from conftest import TINY


@pytest.fixture(scope="module")
def gz_run(tmp_path_factory):
    """The tiny column with gzip frames and contact dumps, run from Python."""
    d = tmp_path_factory.mktemp("files") / "run"
    cfg = rodpile.Config.from_dict({"output.dump_gzip": True}, base=TINY)
    with rodpile.Job(cfg, d, threads=1) as job:
        job.run()
        final = job.state()
        keep = {k: np.array(getattr(final, k)) for k in ["ids", "positions", "quaternions", "velocities"]}
    return str(d), keep


def test_run_reads_config_summary_and_status(gz_run):
    d, _ = gz_run
    r = rodpile.Run(d)
    assert r.status == "done"
    assert r.config.to_dict()["output"]["dump_gzip"] is True
    with open(os.path.join(d, "summary.json")) as fh:
        assert r.summary == json.load(fh)
    assert r.stage("collapse")["f"] == r.summary["stages"][2]["f"]
    with pytest.raises(rodpile.InputError, match="no such run directory"):
        rodpile.Run(os.path.join(d, "nope"))


def test_thermo_and_nout_are_structured_arrays(gz_run):
    d, _ = gz_run
    r = rodpile.Run(d)
    t = r.thermo
    cols = rodpile._rodpile.THERMO_COLUMNS.strip().split(",")
    assert list(t.dtype.names) == cols
    assert t["step"].dtype == np.int64 and t["time"].dtype == np.float64 and t["stage"].dtype.kind == "U"
    with open(os.path.join(d, "thermo.csv")) as fh:
        rows = fh.read().splitlines()[1:]
    assert len(t) == len(rows)
    assert t["stage"][0] == "settle" and t["stage"][-1] == "collapse"
    assert np.all(np.diff(t["step"]) >= 0)
    n = r.nout
    assert list(n.dtype.names) == ["step", "time", "stage_time", "n_out", "f"]
    assert n["f"][-1] == pytest.approx(r.stage("collapse")["f"], abs=1e-6)
    assert np.allclose(n["f"], n["n_out"] / 150)


def test_frames_are_read_lazily_gzip_included(gz_run):
    d, final = gz_run
    fr = rodpile.Run(d).frames
    names = sorted(os.listdir(os.path.join(d, "traj")))
    assert len(fr) == len([x for x in names if x.startswith("frame.")]) > 3
    assert all(x.endswith(".gz") for x in names)
    assert np.all(np.diff(fr.steps) > 0)
    last = fr[-1]
    assert last.step == fr.steps[-1]
    c = fr.contacts(len(fr) - 1)
    assert c.step == last.step and len(c) > 0
    # the last frame is the final state: what the Job held, to the dump's precision
    order = np.argsort(last.ids)
    assert np.array_equal(last.ids[order], np.sort(final["ids"]))
    fo = np.argsort(final["ids"])
    assert np.allclose(last.positions[order], final["positions"][fo], rtol=0, atol=1e-12)
    assert np.allclose(last.quaternions[order], final["quaternions"][fo], rtol=0, atol=1e-12)
    with gzip.open(fr._list[0][1], "rt") as fh:
        assert fh.readline().startswith("ITEM: ")


def test_stage_dumps_contact_dumps_and_checkpoints(gz_run):
    d, _ = gz_run
    r = rodpile.Run(d)
    s = r.stage_state("settle")
    assert s.n == 150 and s.box["periodic"] == (True, True, False)
    assert s.time == pytest.approx(r.stage("settle")["end_time"], abs=1e-9)
    c = r.stage_contacts("settle")
    a = c.arrays()
    assert len(c) == len(a["id_i"]) and c.step == s.step
    ck = r.checkpoint()
    assert ck["stage_index"] == 3 and ck["state"].n == 150  # written after the last stage
    assert ck["forces"].shape == (150, 3) and ck["pair_histories"] >= 0
    assert rodpile.Config.from_toml(ck["config_toml"]) == r.config
    assert "floor_z" in ck["scalars"]
    assert rodpile.read_dump(os.path.join(d, "final.dump")).n == 150


def test_a_damaged_file_raises_with_its_name(tmp_path):
    p = tmp_path / "x.dump"
    p.write_text("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\n")
    with pytest.raises(rodpile.FormatError, match=r"x\.dump:4: unexpected end of file"):
        rodpile.read_dump(str(p))
    q = tmp_path / "bad.bin"
    q.write_bytes(b"not a checkpoint at all")
    with pytest.raises(rodpile.FormatError, match="bad.bin"):
        rodpile.read_checkpoint(str(q))
    assert issubclass(rodpile.FormatError, ValueError)


def test_one_summary_reader_for_a_repeated_stage(tmp_path):
    cfg = rodpile.Config.from_dict({"run.stages": ["prepare", "settle", "dynamics", "settle", "collapse"],
                                    "settle.t_max": 20.0, "dynamics.t_max": 10.0, "collapse.t_max": 10.0},
                                   base=TINY)
    with rodpile.Job(cfg, tmp_path / "rep", threads=1) as job:
        s = job.run()
    names = [x["name"] for x in s["stages"]]
    assert names.count("settle") == 2
    r = rodpile.Run(tmp_path / "rep")
    last = r.stage("settle")
    assert last == s["stages"][3] != s["stages"][1]
    assert r.stage_state("settle").time == pytest.approx(last["end_time"], abs=1e-9)


def test_csv_edge_cases(tmp_path):
    p = tmp_path / "thermo.csv"
    p.write_text(rodpile._rodpile.THERMO_COLUMNS)
    t = rodpile.read_thermo(p)  # header only
    assert len(t) == 0 and t["stage"].dtype.kind == "U"
    p.write_text("step,stage,contacts\n0,settle,nan\n100,settle,3\n")
    t = rodpile.read_thermo(p)  # an older log's missing column (nan) stays float
    assert t["step"].dtype == np.int64 and t["contacts"].dtype == np.float64 and np.isnan(t["contacts"][0])
