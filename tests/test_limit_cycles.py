"""Describing-function analysis of the lift saturation (analysis/limit_cycles.py), checked
against the linearisation (the loop it uses has the channel's closed-loop poles) and against
simulations started near the predicted amplitudes."""

from __future__ import annotations

import control
import numpy as np
import pytest

from quadadrc.analysis.limit_cycles import (
    allocation_nonlinearity,
    analyse_limit_cycles,
    nonlinearity_loop,
    simulate_cycle,
)
from quadadrc.analysis.linear import _siso, linear_model
from quadadrc.model.dynamics import CHANNELS

LAG_DELAY = {"motor_tau": 0.05, "sensor_delay": 0.03}


@pytest.mark.parametrize("kw", [{}, LAG_DELAY])
def test_the_loop_the_nonlinearity_sees_has_the_channels_closed_loop_poles(kw):
    lm = linear_model("ladrc", "hover", **kw)
    for ch in ("z", "phi"):
        H = nonlinearity_loop(lm, ch)
        L = -_siso(lm.opened(list(CHANNELS)), f"du_{ch}", f"u_{ch}")
        pH = np.sort_complex(control.poles(control.feedback(H, 1)))
        pL = np.sort_complex(control.poles(control.feedback(L, 1)))
        assert pH.real.max() == pytest.approx(pL.real.max(), abs=1e-6)


def test_allocation_nonlinearity_is_linear_below_its_threshold_and_bends_after():
    lm = linear_model("ladrc", "hover")
    cl = lm.closed_loop
    from quadadrc.analysis.limit_cycles import _hover_u
    F, thr = allocation_nonlinearity(cl, "phi", _hover_u(cl, lm.trim))
    # The roll pair reaches 0 N first: below it F(u) = u; above it the moment grows at half
    # the slope (the other pair still rises) until it reaches lift_max.
    assert F(0.5 * thr) == pytest.approx(0.5 * thr, rel=1e-9)
    assert F(-0.9 * thr) == pytest.approx(-0.9 * thr, rel=1e-9)
    slope = (F(1.6 * thr) - F(1.2 * thr)) / (0.4 * thr)
    assert slope == pytest.approx(0.5, rel=1e-6)
    # The threshold: the hover lift m g / 4 over the largest roll column of the mixer's
    # inverse (Eq. 12), U2 = u_phi in the paper's allocation.
    from quadadrc.model.dynamics import mixer_inverse
    v = cl.vehicle
    col = np.abs(np.asarray(mixer_inverse(v.total_mass, v))[:, 1])
    assert thr == pytest.approx(v.total_mass * v.g / 4 / col.max(), rel=1e-9)


@pytest.mark.slow
def test_no_cycle_predicted_or_seen_for_the_nominal_loop():
    a = analyse_limit_cycles("ladrc", channels=("z", "psi"))
    for ch in ("z", "psi"):
        assert a[ch].cycles == []
        r = simulate_cycle("ladrc", ch, 1.2 * a[ch].threshold, t_final=15.0)
        assert r["status"] == "ok" and not r["oscillating"]


@pytest.mark.slow
def test_predicted_cycle_with_lag_and_delay_is_seen_in_simulation():
    a = analyse_limit_cycles("ladrc", channels=("phi",), **LAG_DELAY)
    (c,) = a["phi"].cycles
    for f in (0.3, 1.0):
        r = simulate_cycle("ladrc", "phi", f * c.amplitude, t_final=20.0, **LAG_DELAY)
        assert r["oscillating"]
        assert r["amplitude"] == pytest.approx(c.amplitude, rel=0.10)
        assert r["frequency_rad_s"] == pytest.approx(c.frequency_rad_s, rel=0.03)
