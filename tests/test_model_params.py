import math

import pytest

from quadadrc.model.params import LoadRelease, VehicleParams, check_range


def test_defaults_are_table1_and_case1():
    p = VehicleParams()
    assert (p.vehicle_mass, p.load_mass, p.Ix, p.Iy, p.Iz, p.arm, p.drag, p.g) == \
        (5.0, 3.0, 0.8, 0.8, 1.5, 0.15, 0.21, 9.8)
    assert p.total_mass == 8.0


def test_default_lift_limit_holds_case1_attitude_with_margin():
    p = VehicleParams()
    hold = p.total_mass * p.g / (4 * math.cos(math.radians(45)) * math.cos(math.radians(35)))
    assert p.lift_max > 1.5 * hold


@pytest.mark.parametrize("kw, field", [
    ({"vehicle_mass": -1.0}, "vehicle_mass"),
    ({"load_mass": -0.1}, "load_mass"),
    ({"load_mass": 7.0}, "load_mass"),
    ({"Ix": 0.0}, "Ix"),
    ({"Iz": -1.0}, "Iz"),
    ({"arm": 0.0}, "arm"),
    ({"drag": float("nan")}, "drag"),
    ({"g": float("nan")}, "g"),
    ({"lift_max": 10.0}, "lift_max"),
    ({"arm_model": "other"}, "arm_model"),
    ({"release": LoadRelease(kind="ramp", final_load=4.0)}, "release.final_load"),
])
def test_validation_names_field_and_range(kw, field):
    with pytest.raises(ValueError) as exc:
        VehicleParams(**kw)
    msg = str(exc.value)
    assert msg.startswith(field)
    assert "allowed" in msg


def test_release_validation():
    with pytest.raises(ValueError, match="release.t_end"):
        LoadRelease(kind="ramp", t_start=5.0, t_end=5.0)
    with pytest.raises(ValueError, match="release.kind"):
        LoadRelease(kind="jump")


def test_check_range_messages():
    with pytest.raises(ValueError, match=r"x = 'abc' is not a number; allowed range \[0, 1\]"):
        check_range("x", "abc", 0, 1)
    with pytest.raises(ValueError, match=r"allowed range \(0, inf\)"):
        check_range("x", 0.0, 0.0, None, lo_open=True)


def test_with_overrides_rejects_unknown_name():
    with pytest.raises(ValueError, match="unknown vehicle parameter 'mass'"):
        VehicleParams().with_overrides(mass=3.0)
