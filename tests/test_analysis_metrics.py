import math

import numpy as np
import pytest

from quadadrc.sim.metrics import step_metrics


def test_first_order_response():
    t = np.linspace(0, 20, 200001)
    m = step_metrics(t, 1 - np.exp(-t), np.ones_like(t))
    assert m.rise_time == pytest.approx(math.log(9), abs=1e-6)
    assert m.settling_time == pytest.approx(math.log(50), abs=1e-6)
    assert m.overshoot == 0.0
    assert m.iae == pytest.approx(1.0, rel=1e-6)
    assert m.itae == pytest.approx(1.0, rel=1e-4)


def test_second_order_overshoot():
    zeta, wn = 0.3, 2.0
    wd = wn * math.sqrt(1 - zeta ** 2)
    t = np.linspace(0, 30, 300001)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t)
                                      + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t))
    m = step_metrics(t, 2.0 * y, np.full_like(t, 2.0))
    assert m.overshoot == pytest.approx(100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2)),
                                        rel=1e-6)


def test_not_settled_and_zero_step():
    t = np.linspace(0, 1, 101)
    m = step_metrics(t, 0.5 * t, np.ones_like(t))
    assert m.settling_time is None and m.rise_time is None
    m0 = step_metrics(t, np.zeros_like(t), np.zeros_like(t))
    assert m0.overshoot == 0.0 and m0.settling_time is None
