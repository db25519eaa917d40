"""Configurations from Python go through the CLI's validation: a bad key or value raises
ConfigError naming the key and the allowed keys or range; a file's error names its line."""
import pytest

import rodpile
from conftest import TINY


def test_from_file_equals_the_cli_config():
    c = rodpile.Config.from_file(TINY)
    d = c.to_dict()
    assert d["system"]["rods"] == 150 and d["system"]["length"] == 2.0
    assert d["run"]["stages"] == ["prepare", "settle", "collapse"]
    assert rodpile.Config.from_toml(c.to_toml()) == c


def test_from_dict_nested_and_flat_agree():
    a = rodpile.Config.from_dict({"system": {"rods": 2000, "length": 4}, "contact": {"mu": 0.2}})
    b = rodpile.Config.from_dict({"system.rods": 2000, "system.length": 4.0, "contact.mu": 0.2})
    c = rodpile.config(system__rods=2000, system__length=4, contact__mu=0.2)
    assert a == b == c
    assert a.to_dict()["contact"]["mu"] == 0.2
    # a base: the file's keys, then the dict's
    t = rodpile.Config.from_dict({"contact.mu": 0.7}, base=TINY)
    assert t.to_dict()["contact"]["mu"] == 0.7 and t.to_dict()["system"]["rods"] == 150


def test_a_bad_value_names_the_key_and_its_range():
    with pytest.raises(rodpile.ConfigError, match=r"contact\.mu = -1.*must be >= 0"):
        rodpile.Config.from_dict({"contact": {"mu": -1}})


def test_an_unknown_key_names_the_allowed_ones():
    with pytest.raises(rodpile.ConfigError, match=r"unknown key 'frob' in \[contact\].*allowed: kn, kt"):
        rodpile.Config.from_dict({"contact.frob": 1})


def test_a_wrong_type_is_refused():
    with pytest.raises(rodpile.ConfigError, match="system.rods"):
        rodpile.Config.from_dict({"system.rods": "many"})
    with pytest.raises(rodpile.ConfigError, match="not a TOML value"):
        rodpile.Config.from_dict({"system.rods": object()})


def test_a_file_error_names_its_line(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[system]\nrods = 100\n\n[contact]\nmu = -0.5\n")
    with pytest.raises(rodpile.ConfigError, match=r"contact\.mu = -0\.5.*line 5"):
        rodpile.Config.from_file(str(p))


def test_the_errors_are_value_errors():
    assert issubclass(rodpile.ConfigError, ValueError)
    assert issubclass(rodpile.InputError, ValueError)
    assert issubclass(rodpile.WriteError, OSError)


def test_strings_and_numpy_values_become_toml():
    import numpy as np
    path = '/tmp/a "quoted"\\ name \U0001F600\t.dump'
    c = rodpile.Config.from_dict({"system.from": path, "collapse.until_rest": np.bool_(True),
                                  "system.rods": np.int64(300), "contact.mu": np.float64(0.25)}, base=TINY)
    d = c.to_dict()
    assert d["system"]["from"] == path and d["collapse"]["until_rest"] is True
    assert d["contact"]["mu"] == 0.25 and d["system"]["rods"] == 300


def test_walls_are_a_list_of_dicts():
    c = rodpile.Config.from_dict({"walls": [{"type": "cylinder", "point": [5, 5, 0], "radius": 4.5},
                                            {"name": "lid", "normal": [0, 0, -1], "point": [0, 0, 30]}]})
    w = c.to_dict()["walls"]
    assert [x["name"] for x in w] == ["wall1", "lid"]
    assert w[0]["radius"] == 4.5 and w[0]["z_lo"] is None
    # to_dict round-trips (unset keys are left out), and the errors name walls[k].key
    assert rodpile.Config.from_dict({"walls": w}) == c
    with pytest.raises(rodpile.ConfigError, match=r"walls\[1\]\.radius = 0.*must be > 0 for a cylinder"):
        rodpile.Config.from_dict({"walls": [{"type": "cylinder"}]})
