"""quadadrc.to_nlsys: the CasADi graph as a python-control NonlinearIOSystem, checked against
simulate (an independent integrator: scipy's LSODA against CVODES) and linearize (python-
control's finite differences against CasADi's exact Jacobian)."""

from __future__ import annotations

import math
import warnings

import control
import numpy as np
import pytest

import quadadrc
from quadadrc import to_nlsys  # the top level's: it takes the paper's case numbers
from quadadrc.analysis.nlsys import hover_state


def test_closed_loop_response_matches_simulate():
    r = quadadrc.simulate(1, "ladrc", t_final=1.5)
    sys = to_nlsys("ladrc", case=1)
    from quadadrc.analysis.studies.cases import prepare
    x0 = prepare(1, "ladrc").closed_loop.x0
    U = np.zeros((sys.ninputs, len(r.t)))
    U[:4] = np.array([6.0, math.radians(45), math.radians(35), math.radians(55)])[:, None]
    resp = control.input_output_response(sys, r.t, U, X0=x0, solve_ivp_method="LSODA",
                                         solve_ivp_kwargs={"rtol": 1e-9, "atol": 1e-11})
    for i, ch in enumerate(("z", "phi", "theta", "psi")):
        np.testing.assert_allclose(resp.outputs[i], r[ch], atol=1e-6)
    np.testing.assert_allclose(resp.outputs[4], r["u_z"], atol=1e-4 * np.abs(r["u_z"]).max())


def test_linearization_matches_the_exact_jacobian_and_find_eqpt_finds_the_trim():
    sys = to_nlsys("ladrc", case="hover")
    xe = hover_state("ladrc")
    ue = [6.0, 0, 0, 0] + [0.0] * 8
    assert np.abs(sys.dynamics(0.0, xe, ue)).max() < 1e-9
    lin = control.linearize(sys, xe, ue)
    exact = quadadrc.linearize("ladrc", "hover")
    idx = [sys.state_labels.index(n) for n in exact.state_labels]
    A = lin.A[np.ix_(idx, idx)]
    assert np.abs(A - exact.A).max() < 1e-6 * np.abs(exact.A).max()
    xs = xe.copy()
    xs[sys.state_labels.index("vz")] += 0.3
    xs[sys.state_labels.index("z2_z")] += 0.1
    fixed = [sys.state_labels.index(n) for n in ("x", "y", "z", "phi", "theta", "psi")]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        xeq, _, res = control.find_eqpt(sys, xs, ue, iu=list(range(12)), ix=fixed,
                                        return_result=True, root_method="lm")
    assert res.success and np.abs(xeq - xe).max() < 1e-6


def test_plant_alone_in_hover_and_with_lagging_rotors():
    p = to_nlsys(case="hover", plant=True, motor_tau=0.05)
    assert "rotor_L1" in p.state_labels and p.input_labels[:4] == ["L1", "L2", "L3", "L4"]
    v = quadadrc.VehicleParams()
    x = np.zeros(p.nstates)
    x[p.state_labels.index("z")] = 6.0
    hover = v.total_mass * v.g / 4
    x[[p.state_labels.index(f"rotor_L{i}") for i in range(1, 5)]] = hover
    u = [hover] * 4 + [0.0] * 7
    assert np.abs(p.dynamics(0.0, x, u)).max() < 1e-12
    # A step of command: the rotor state moves at (cmd - L) / tau.
    u2 = [hover + 1.0] * 4 + [0.0] * 7
    dx = p.dynamics(0.0, x, u2)
    assert dx[p.state_labels.index("rotor_L1")] == pytest.approx(1.0 / 0.05)
    np.testing.assert_allclose(p.output(0.0, x, u), [6.0, 0, 0, 0], atol=1e-12)


def test_a_case_given_with_a_closed_loop_is_refused():
    # probe finding 5: to_nlsys(closed_loop, case=2) was accepted and ignored
    from quadadrc.analysis.studies.cases import prepare
    from quadadrc.validation import InputError
    cl = prepare(1, "ladrc").closed_loop
    for case in (1, 2, "hover"):
        with pytest.raises(InputError, match=r"^case = .* given with a ClosedLoop"):
            to_nlsys(cl, case=case)
    with pytest.raises(InputError, match=r"^case = 99 is not known"):   # named first
        to_nlsys(cl, case=99)
    assert to_nlsys(cl).nstates == cl.n_states
    assert to_nlsys("ladrc").nstates == to_nlsys("ladrc", 2).nstates == cl.n_states
    assert np.array_equal(hover_state(cl), np.asarray(cl.x0, float))
