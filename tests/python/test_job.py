"""Runs driven from Python: the same files, bitwise, as `rodpile run` (in one piece or many);
the progress callback runs while the simulation steps and can stop it; Ctrl-C writes a
checkpoint and raises KeyboardInterrupt; the GIL is released; the directory lock holds."""
import os
import signal
import subprocess
import threading
import time

import pytest

import rodpile
from conftest import RODPILE, TINY, same_files


def test_one_call_equals_the_cli(cli_run, tmp_path):
    with rodpile.Job(rodpile.Config.from_file(TINY), tmp_path / "py", threads=1) as job:
        s = job.run()
        assert job.finished and s["status"] == "done"
    same_files(cli_run, str(tmp_path / "py"))


def test_pieces_stages_and_threads_equal_the_cli(cli_run, tmp_path):
    job = rodpile.Job(TINY, tmp_path / "py", threads=2)  # a path is a config too
    assert job.stage == "prepare"
    job.run(stage="prepare")
    assert job.stage == "settle" and job.stage_step == 0
    job.run(steps=1234)
    assert job.stage == "settle" and job.stage_step == 1234
    job.run(steps=0)
    assert job.stage_step == 1234
    job.run(stage="settle")
    assert job.stage == "collapse"
    job.run()
    assert job.finished and job.stage == ""
    job.close()
    same_files(cli_run, str(tmp_path / "py"))
    with pytest.raises(rodpile.InputError, match="closed"):
        job.run()


def test_the_callback_runs_while_stepping_and_can_stop_the_run(cli_run, tmp_path):
    seen = []

    def cb(p):
        seen.append(p)
        return not (p["stage"] == "settle" and abs(p["stage_time"] - 20.0) < 1e-9)

    job = rodpile.Job(TINY, tmp_path / "py", threads=1, progress=cb)
    s = job.run()  # stops at settle t = 20, with a checkpoint
    assert not job.finished and job.stage == "settle" and job.stage_step == 2000
    assert s["stages"][-1]["name"] == "prepare"
    assert os.path.exists(tmp_path / "py" / "checkpoint.bin")
    job.run()
    assert job.finished
    job.close()
    same_files(cli_run, str(tmp_path / "py"))
    rows = [p for p in seen if not p["stage_done"]]
    assert [p["stage"] for p in seen if p["stage_done"]] == ["prepare", "settle", "collapse"]
    # thermo_interval = 2: rows at stage times 2, 4, ... in order, with the run's numbers
    settle = [p["stage_time"] for p in rows if p["stage"] == "settle"]
    assert settle == pytest.approx([2.0 * k for k in range(1, 31)])
    assert all(p["stages"] == 3 and p["ke_per_rod"] >= 0 and p["contacts"] >= 0 for p in rows)
    assert all(b["step"] > a["step"] for a, b in zip(rows, rows[1:]) if a["stage"] == b["stage"])


def test_an_exception_in_the_callback_propagates_after_a_checkpoint(tmp_path):
    class Boom(Exception):
        pass

    def cb(p):
        if p["stage"] == "settle" and p["stage_time"] >= 10:
            raise Boom("from the callback")

    job = rodpile.Job(TINY, tmp_path / "py", threads=1, progress=cb)
    with pytest.raises(Boom):
        job.run()
    assert job.stage_step == 1000 and os.path.exists(tmp_path / "py" / "checkpoint.bin")
    job.progress = None
    job.run()
    assert job.finished


def test_ctrl_c_writes_a_checkpoint_and_raises_keyboard_interrupt(cli_run, tmp_path):
    before = signal.getsignal(signal.SIGINT)
    sent = []

    def cb(p):
        if not sent and p["stage"] == "collapse" and p["stage_time"] >= 10:
            sent.append(p["step"])
            os.kill(os.getpid(), signal.SIGINT)

    job = rodpile.Job(TINY, tmp_path / "py", threads=1, progress=cb)
    with pytest.raises(KeyboardInterrupt, match="checkpoint written"):
        job.run()
    assert signal.getsignal(signal.SIGINT) is before
    with pytest.raises(KeyboardInterrupt):  # the interpreter's own C handler is back too
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.5)
    assert job.stage == "collapse" and os.path.exists(tmp_path / "py" / "checkpoint.bin")
    job.close()
    # The checkpoint continues in another process, the CLI, to the same files.
    subprocess.run([RODPILE, "run", "--resume", str(tmp_path / "py"), "--progress", "off"], check=True)
    same_files(cli_run, str(tmp_path / "py"))


def test_the_gil_is_released_while_stepping(tmp_path):
    job = rodpile.Job(TINY, tmp_path / "py", threads=1)
    job.run(stage="prepare")
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    t0 = time.monotonic()
    job.run(stage="settle")
    t1 = time.monotonic()
    stop.set()
    t.join()
    during = [x for x in ticks if t0 < x < t1]
    # Held, the GIL would keep the other thread from running at all while settle steps.
    assert len(during) >= 3, f"the other thread ran {len(during)} times in {t1 - t0:.3f} s of stepping"


def test_one_writer_per_directory(tmp_path):
    d = tmp_path / "py"
    job = rodpile.Job(TINY, d, threads=1)
    job.run(steps=100)
    assert rodpile.run_status(str(d)) == "running"
    with pytest.raises(rodpile.LockedError, match="pid"):
        rodpile.Job.resume(d)
    r = subprocess.run([RODPILE, "run", "--resume", str(d)], capture_output=True, text=True)
    assert r.returncode == 4 and "pid" in r.stderr
    job.close()
    assert rodpile.run_status(str(d)) == "resumable"
    with pytest.raises(rodpile.InputError, match="already holds a checkpoint"):
        rodpile.Job(TINY, d)
    j2 = rodpile.Job.resume(d, threads=1)
    assert j2.stage == "settle" and j2.stage_step == 100
    j2.run()
    j2.close()
    assert rodpile.run_status(str(d)) == "done"
    with pytest.raises(rodpile.AlreadyFinished):
        rodpile.Job.resume(d)


def test_bad_arguments_are_refused(tmp_path):
    with pytest.raises(rodpile.InputError, match="threads = -3"):
        rodpile.Job(TINY, tmp_path / "a", threads=-3)
    job = rodpile.Job(TINY, tmp_path / "b", threads=1)
    with pytest.raises(rodpile.InputError, match="steps = -1"):
        job.run(steps=-1)
    with pytest.raises(rodpile.InputError, match="dynamics.*not among the stages"):
        job.run(stage="dynamics")
    with pytest.raises(rodpile.InputError, match="no state yet"):
        job.state()
    job.close()


def test_branch_from_python(tmp_path):
    job = rodpile.Job(TINY, tmp_path / "parent", threads=1)
    job.run(stage="settle")
    job.close()
    b = rodpile.Job.branch(tmp_path / "parent", tmp_path / "child", set={"contact.mu": 0.3}, threads=1)
    assert b.stage == "collapse"
    b.run()
    assert b.config.to_dict()["contact"]["mu"] == 0.3
    assert b.summary["branch"]["set"] == ["contact.mu = 0.3"]
    b.close()


def test_a_failed_write_raises_write_error_and_resume_redoes_it(cli_run, tmp_path):
    d = tmp_path / "py"
    job = rodpile.Job(TINY, d, threads=1)
    job.run(steps=2500)
    os.rename(d / "traj", d / "traj.away")
    (d / "traj").write_text("not a directory\n")
    with pytest.raises(rodpile.WriteError, match=r"traj/frame\.000000004000\.dump.*checkpoint written at step 4000"):
        job.run()
    with pytest.raises(rodpile.InputError, match="failed write"):
        job.run()  # it cannot go on in memory
    job.close()
    assert rodpile.run_status(str(d)) == "failed"
    os.remove(d / "traj")
    os.rename(d / "traj.away", d / "traj")
    with rodpile.Job.resume(d, threads=1) as again:
        again.run()
    same_files(cli_run, str(d))


def test_a_stop_at_a_stage_end_and_the_last_stage_end(cli_run, tmp_path):
    job = rodpile.Job(TINY, tmp_path / "py", threads=1, progress=lambda p: not p["stage_done"])
    assert job.run()["stages"][-1]["name"] == "prepare"
    assert job.stage == "settle" and job.stage_step == 0
    job.run()
    assert job.stage == "collapse"
    s = job.run()  # the stop at the last stage's end is moot: the run finishes
    assert job.finished and s["status"] == "done"
    job.close()
    same_files(cli_run, str(tmp_path / "py"))


def test_the_callback_may_read_but_not_drive_the_job(cli_run, tmp_path):
    seen = {}

    def cb(p):
        if p["stage"] == "settle" and not p["stage_done"] and "z" not in seen:
            seen["z"] = float(np.max(job.state().positions[:, 2]))  # reading is fine
            seen["contacts"] = len(job.contacts())
            job.run()  # driving is refused: the error propagates and stops the run

    import numpy as np
    job = rodpile.Job(TINY, tmp_path / "py", threads=1, progress=cb)
    with pytest.raises(rodpile.InputError, match="the Job is running"):
        job.run()
    assert np.isfinite(seen["z"]) and seen["contacts"] >= 0
    with pytest.raises(rodpile.InputError, match="the Job is running"):
        def closer(p):
            job.close()
        job.run(progress=closer)
    job.progress = None  # the per-call callback did not stick, the Job's own is replaced here
    job.run()
    job.close()
    same_files(cli_run, str(tmp_path / "py"))


def test_one_job_runs_at_a_time(tmp_path):
    a = rodpile.Job(TINY, tmp_path / "a", threads=1)
    b = rodpile.Job(TINY, tmp_path / "b", threads=1)
    errors = []

    def cb(p):
        if not errors:
            try:
                b.run(steps=10)
            except rodpile.InputError as e:
                errors.append(str(e))

    a.run(stage="settle", progress=cb)
    assert errors and "another Job of this process is running" in errors[0]
    b.run(steps=10)  # and when a is done, b runs
    a.close()
    b.close()


def test_a_tube_lift_run_from_python(tmp_path):
    # The tube-lift workflow (docs/walls.md) at tiny size: the lift's f(t), the tube's force on
    # thermo and the wall ids of the contacts.
    cfg = rodpile.Config.from_dict({
        "run": {"stages": ["prepare", "settle", "lift"], "threads": 1},
        "system": {"rods": 30, "length": 4.0, "phi0": 0.1},
        "prepare": {"protocol": "pour"},
        "tube": {"diameter": 8.0, "lift_speed": 0.05},
        "settle": {"t_max": 800.0}, "lift": {"t_max": 600.0},
        "output": {"progress": "off", "dump_interval": 0.0}})
    with rodpile.Job(cfg, tmp_path / "tube") as job:
        job.run(stage="settle")
        walls = job.contacts().arrays()["wall"]
        assert (walls == 1000).sum() > 0 and (walls == 0).sum() > 0
        job.run()
    run = rodpile.Run(tmp_path / "tube")
    assert run.status == "done"
    lift = run.stage("lift")
    assert len(run.lift_nout) > 10 and run.lift_nout["f"][-1] == pytest.approx(lift["f"])
    assert "wall_tube_fz" in run.thermo.dtype.names
