import casadi as ca
import numpy as np
import pytest

from quadadrc.sim.references import ReferenceSet, SmoothStep, Step


def test_smooth_step_derivatives_are_exact():
    s = SmoothStep(6.0, t0=1.0, duration=2.0, initial=1.0)
    t = ca.SX.sym("t")
    r, rd, rdd = s.expr(t)
    f = ca.Function("f", [t], [ca.jacobian(r, t) - rd, ca.jacobian(rd, t) - rdd])
    for ti in np.linspace(0.0, 4.0, 41):
        a, b = f(ti)
        assert abs(float(a)) < 1e-12 and abs(float(b)) < 1e-12
    assert s.evaluate(0.5) == (1.0, 0.0, 0.0)
    assert s.evaluate(3.5) == (6.0, 0.0, 0.0)
    assert s.evaluate(2.0)[0] == pytest.approx(3.5)


def test_step_and_case1_values():
    assert Step(2.0, t0=1.0).evaluate(0.5) == (0.0, 0.0, 0.0)
    assert Step(2.0, t0=1.0).evaluate(1.5) == (2.0, 0.0, 0.0)
    f = ReferenceSet.case1().final_values()
    assert f == pytest.approx({"z": 6.0, "phi": np.pi / 4, "theta": 35 * np.pi / 180,
                               "psi": 55 * np.pi / 180})


def test_bad_reference_values():
    with pytest.raises(ValueError, match="duration"):
        SmoothStep(1.0, duration=0.0)
    with pytest.raises(ValueError, match="not finite"):
        Step(float("inf"))
