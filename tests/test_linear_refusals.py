"""What a careless call of the linear analyses gets: an InputError naming what it gave (a
hostile probe's findings, each one a case here)."""

from __future__ import annotations

import pytest

import quadadrc
from quadadrc.analysis.linear import (
    analyse,
    discrete_model,
    linear_model,
    loop_transfer,
    sampled_limit,
)
from quadadrc.validation import InputError

CASES = [
    (lambda: analyse("ladrc", ts=0.01, progress=1), "progress = 1 is not callable"),
    (lambda: sampled_limit("bp-ladrc", "z", 0.01, iters=3), "acts on the loop at this point"),
    (lambda: discrete_model("ladrc", ts=0.01).loop("x"), "ch = 'x' is not a channel"),
    (lambda: loop_transfer(linear_model("ladrc"), "x"), "ch = 'x' is not a channel"),
    (lambda: sampled_limit("ladrc", "z", 0.01, ratio=1e-9), "ratio = 1e-09 leaves no w0"),
    (lambda: sampled_limit("ladrc", "z", 0.01, ratio=1e9), "ratio = 1e+09 leaves no w0"),
    (lambda: quadadrc.OperatingPoint(pitch_deg=86), "op.pitch_deg = 86 deg"),
    (lambda: quadadrc.OperatingPoint(load_mass=-1), "op.load_mass = -1"),
    (lambda: quadadrc.loop_transfer("ladrc", "z", quadadrc.OperatingPoint(load_mass=1.0),
                                    load_mass=3), "both give the load"),
    (lambda: discrete_model(linear_model("ladrc"), op=quadadrc.OperatingPoint(roll_deg=20),
                            ts=0.01), "op given with a LinearModel"),
    (lambda: analyse("ladrc", discretization="tustin"), "discretization applies to the"),
    (lambda: quadadrc.loop_transfer("ladrc", "z", case=1), "case is not an override"),
]


@pytest.mark.parametrize("call, named", CASES, ids=[c[1][:30] for c in CASES])
def test_a_careless_call_is_one_input_error_naming_what_was_given(call, named):
    with pytest.raises(InputError) as e:
        call()
    assert named in str(e.value) and "\n" not in str(e.value)


def test_the_allowed_forms_still_work():
    assert analyse("ladrc", ts=0.01, discretization="zoh").spectral_radius < 1.0
    assert quadadrc.OperatingPoint(pitch_deg=84.9).theta == pytest.approx(
        quadadrc.OperatingPoint(theta=1.4818).theta, abs=1e-4)
    lm = linear_model("ladrc", quadadrc.OperatingPoint(load_mass=1.0))
    assert lm.closed_loop.vehicle.load_mass == 1.0
    assert discrete_model(lm, ts=0.01).linear is lm
