"""State and contacts as numpy arrays: shapes and dtypes of every array, read-only views and
the rule for when they go stale, state edits checked before they apply."""
import numpy as np
import pytest

import rodpile
from conftest import TINY


@pytest.fixture
def settled(tmp_path):
    job = rodpile.Job(TINY, tmp_path / "py", threads=1)
    job.run(stage="settle")
    yield job
    job.close()


def test_every_state_array_has_its_shape_and_dtype(settled):
    st = settled.state()
    n = st.n
    assert n == 150 == len(st)
    expect = {"ids": ((n,), np.int64), "positions": ((n, 3), np.float64), "quaternions": ((n, 4), np.float64),
              "velocities": ((n, 3), np.float64), "angular_momenta": ((n, 3), np.float64),
              "images": ((n, 3), np.int32), "axes": ((n, 3), np.float64),
              "angular_velocities": ((n, 3), np.float64)}
    for name, (shape, dtype) in expect.items():
        a = getattr(st, name)
        assert a.shape == shape and a.dtype == dtype, name
    assert sorted(st.ids.tolist()) == list(range(n))
    assert np.allclose(np.linalg.norm(st.axes, axis=1), 1.0, atol=1e-12)
    assert np.allclose(np.linalg.norm(st.quaternions, axis=1), 1.0, atol=1e-12)
    # the axis is R(q) e_z: for q = (w, x, y, z), u = (2(xz + wy), 2(yz - wx), 1 - 2(x^2 + y^2))
    w, x, y, z = st.quaternions.T
    u = np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=1)
    assert np.allclose(u, st.axes, atol=1e-12)
    assert st.box["periodic"] == (True, True, False)
    assert st.shape["length"] == 2.0 and st.shape["diameter"] == 1.0 and st.shape["mass"] == 1.0
    assert st.live and abs(st.time - 60.0) < 1e-6
    ke_t, ke_r = st.kinetic_energy()
    assert ke_t == pytest.approx(0.5 * st.shape["mass"] * np.sum(st.velocities ** 2), rel=1e-12)


def test_views_are_read_only_and_refreshed_by_the_next_state_call(settled):
    st = settled.state()
    x = st.positions
    with pytest.raises(ValueError):
        x[0, 0] = 1.0
    kept = np.array(x)  # a copy keeps the values of its moment
    settled.run(steps=500)  # x is now undefined (the run may have refreshed it for its outputs)
    fresh = settled.state().positions
    assert not np.array_equal(fresh, kept)
    assert np.array_equal(x, fresh)  # the same memory, refreshed in place


def test_every_contact_array_has_its_shape_and_dtype(settled):
    c = settled.contacts()
    a = c.arrays()
    m = len(c)
    assert m > 0 and c.step == settled.state().step
    vec = {"point", "normal", "fn", "ft", "xi"}
    for k, v in a.items():
        assert v.shape == ((m, 3) if k in vec else (m,)), k
    assert a["id_i"].dtype == np.int64 and a["id_j"].dtype == np.int64
    for k in ["sliding", "spring_cap", "opening", "end_i", "end_j", "floor"]:
        assert a[k].dtype == np.bool_, k
    assert a["kind"].dtype == np.int8 and set(np.unique(a["kind"])) <= {-1, 0, 1, 2}
    fl = a["floor"]
    assert fl.any() and (~fl).any()
    assert (a["id_j"][fl] == -1).all() and (a["kind"][fl] == -1).all() and set(a["cap"][fl]) <= {0, 1}
    assert np.allclose(np.linalg.norm(a["normal"], axis=1), 1.0)
    assert np.allclose(a["f_n"], np.einsum("ij,ij->i", a["fn"], a["normal"]))
    assert np.allclose(a["f_t"], np.linalg.norm(a["ft"], axis=1))
    assert (a["overlap"] > 0).all()
    rr = ~fl
    assert rodpile.sliding_fraction(c) == pytest.approx(a["sliding"][rr].mean())


def test_state_edits_are_checked_then_applied(settled):
    st = settled.state()
    n = st.n
    with pytest.raises(rodpile.InputError, match=r"velocities: expected an array of shape \(150, 3\)"):
        settled.set_state(velocities=np.zeros((n, 2)))
    bad = np.zeros((n, 3))
    bad[7, 1] = np.nan
    with pytest.raises(rodpile.InputError, match=r"velocities\[7, 1\] = nan: must be finite"):
        settled.set_state(velocities=bad)
    assert np.isfinite(settled.state().velocities).all()  # nothing changed
    settled.set_state(velocities=np.zeros((n, 3)), angular_momenta=np.zeros((n, 3)))
    s2 = settled.state()
    assert (s2.velocities == 0).all() and (s2.angular_momenta == 0).all()
    # periodic x: a position beyond the box is wrapped and its image counted
    p = np.array(s2.positions)
    img = np.array(s2.images)
    lx = s2.box["hi"][0] - s2.box["lo"][0]
    p[3, 0] += lx
    settled.set_state(positions=p)
    s3 = settled.state()
    assert s3.positions[3, 0] == pytest.approx(p[3, 0] - lx, abs=1e-12)
    assert s3.images[3, 0] == img[3, 0] + 1
    settled.run(steps=10)  # the edited state steps
    assert settled.state().step == st.step  # (the same views, refreshed)


def test_rods_beyond_an_open_axis_are_accepted(tmp_path):
    job = rodpile.Job(TINY, tmp_path / "py", threads=1)
    job.run(stage="settle")
    job.run(steps=3000)  # the collapse opened y, and rods spread beyond the walls' box
    st = job.state()
    assert st.box["periodic"][1] is False
    p = np.array(st.positions)
    assert ((p[:, 1] < st.box["lo"][1]) | (p[:, 1] > st.box["hi"][1])).any()
    job.set_state(positions=p)  # the engine's own positions are valid input
    p[0, 1] = 2e9
    with pytest.raises(rodpile.InputError, match=r"positions\[0, 1\] = 2000000000.*beyond \|x\| <= 1e9 d"):
        job.set_state(positions=p)
    job.close()


def test_views_outlive_their_job(tmp_path):
    import gc
    job = rodpile.Job(TINY, tmp_path / "py", threads=1)
    job.run(stage="settle")
    x = job.state().positions
    kept = np.array(x)
    job.close()
    del job
    gc.collect()
    assert np.array_equal(x, kept)  # the view keeps the engine's memory alive


def test_repulsive_contacts_push_apart(settled):
    a = settled.contacts().arrays()
    touching = (a["overlap"] > 0) & ~a["opening"]
    assert touching.any()
    assert (a["f_n"][touching] > 0).all()  # f_n = fn . normal, the normal from j to i
