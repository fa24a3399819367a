"""The time-optimal bounds (analysis/min_time.py) against closed forms, the simulator and
themselves (issue 23).

The closed forms are written here from the physics, independently of the solver: the altitude
alone of a level vehicle is a one-dimensional body with linear drag, m v' = F - m g - k v,
F in [0, 4 lift_max], whose time-optimal arrival at rest is one full-lift arc and one zero-lift
arc (each arc solved in closed form; the switch is the root of one scalar equation).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from quadadrc.analysis import min_time as mt
from quadadrc.analysis.studies.cases import get_case, simulate
from quadadrc.controllers import ChannelTuning
from quadadrc.model.params import VehicleParams
from quadadrc.validation import InputError

CASE1 = get_case(1)

# Each IPOPT solve takes 0.5-5 s: the module is "slow" (make test-fast leaves it out).
pytestmark = pytest.mark.slow

H = 6.0          # Case 1's altitude step [m]
COARSE = (40, 80)


def _arcs(m: float, k: float, g: float, fmax: float):
    """Closed-form arcs of m v' = F - m g - k v from rest at z = 0: (z1, v1)(t) under full
    lift, then the zero-lift arc's time to rest and its rise from speed v."""
    tau = m / k
    vinf = (fmax - m * g) / k

    def full(t):
        return vinf * (t - tau * (1 - math.exp(-t / tau))), vinf * (1 - math.exp(-t / tau))

    def coast(v):                                    # time to rest, rise on the way
        s = tau * math.log((v + g * tau) / (g * tau))
        return s, tau * (v + g * tau) * (1 - math.exp(-s / tau)) - g * tau * s

    return full, coast, tau


def altitude_minimum_time(m, k, g, fmax, h):
    full, coast, _ = _arcs(m, k, g, fmax)

    def miss(t1):
        z1, v1 = full(t1)
        return z1 + coast(v1)[1] - h
    t1 = brentq(miss, 1e-6, 20.0, xtol=1e-14)
    return t1 + coast(full(t1)[1])[0]


def altitude_settling_bound(m, k, g, fmax, h, b):
    """The earliest entry into [h - b, h + b] after which the body can stay inside and come to
    rest: the bang-bang arrival at rest at h + b, entering at its crossing of h - b."""
    full, coast, tau = _arcs(m, k, g, fmax)

    def miss(t1):
        z1, v1 = full(t1)
        return z1 + coast(v1)[1] - (h + b)
    t1 = brentq(miss, 1e-6, 20.0, xtol=1e-14)
    z1, v1 = full(t1)
    if z1 >= h - b:                                  # crossed while still lifting
        return brentq(lambda t: full(t)[0] - (h - b), 0.0, t1, xtol=1e-14)

    def z_coast(s):
        return z1 + tau * (v1 + g * tau) * (1 - math.exp(-s / tau)) - g * tau * s
    return t1 + brentq(lambda s: z_coast(s) - (h - b), 0.0, coast(v1)[0], xtol=1e-14)


def test_symmetric_double_integrator_is_two_root_h_over_a():
    # No drag and lift_max = m g / 2: full lift gives +g, none -g, T = 2 sqrt(h / g).
    v = VehicleParams(drag=0.0)
    m = v.vehicle_mass + v.load_mass
    r = mt.minimum_time(CASE1, ["z"], vehicle=v, lift_max=m * v.g / 2, settling=False,
                        use_cache=False)
    assert r.arrival.ok, r.arrival.message
    assert r.minimum_time == pytest.approx(2 * math.sqrt(H / v.g), rel=1e-3)
    # bang-bang: full lift, then none (the switch interval may hold a value in between)
    total = r.lifts.sum(axis=1) / (4 * r.lift_max)
    assert np.mean((total > 0.999) | (total < 0.001)) > 0.95
    assert total[0] > 0.999 and total[-1] < 0.001


@pytest.fixture(scope="module")
def z_alone():
    """Case 1's altitude alone, both problems, as the report solves it (the solve cache is
    shared: in a test session the report's warm-up has usually solved it already)."""
    return mt.minimum_time(CASE1, ["z"])


def test_altitude_with_gravity_and_drag_matches_the_closed_form_per_arc(z_alone):
    v = VehicleParams()
    m, k = v.vehicle_mass + v.load_mass, v.drag
    r = z_alone
    assert r.ok, (r.arrival.message, r.settling and r.settling.message)
    exact = altitude_minimum_time(m, k, v.g, 4 * v.lift_max, H)
    assert r.minimum_time == pytest.approx(exact, rel=5e-3)
    bound = altitude_settling_bound(m, k, v.g, 4 * v.lift_max, H, mt.BAND * H)
    assert r.settling_time_bound == pytest.approx(bound, rel=5e-3)
    # the back-of-the-envelope numbers: about 1.35 s and 1.14 s
    assert 1.3 < exact < 1.4 and 1.1 < bound < 1.2
    # the CVODES re-integration of the optimal lifts reaches the target
    assert r.arrival.residual < mt.CHECK_TOLERANCE * H
    assert r.settling.excursion < 0.05


def test_the_joint_case1_manoeuvre_takes_longer_than_the_altitude_alone(z_alone):
    z = z_alone
    both = mt.minimum_time(CASE1)                   # as the report solves it (cache shared)
    assert both.arrival.ok and z.arrival.ok
    assert both.minimum_time > z.minimum_time * 1.02
    # the target is reached: the final state's outputs at the references, at rest
    names = both.arrival.state_names
    xf = both.arrival.states[-1]
    for ch, ref in both.targets.items():
        assert xf[names.index(ch)] == pytest.approx(ref, abs=1e-6)
    assert all(abs(xf[names.index(n)]) < 1e-6 for n in ("vz", "phi_dot", "theta_dot",
                                                        "psi_dot"))
    # every lift within [0, lift_max], roll and pitch within the limit throughout
    assert both.lifts.min() >= -1e-7 and both.lifts.max() <= both.lift_max + 1e-7
    ang = both.arrival.states[:, [names.index("phi"), names.index("theta")]]
    assert np.abs(ang).max() <= mt.ANGLE_LIMIT + 1e-7      # IPOPT relaxes bounds by ~1e-8


def test_a_larger_lift_limit_is_never_slower():
    a = mt.minimum_time(CASE1, ["z"], settling=False, mesh=COARSE, use_cache=False, lift_max=40.0)
    b = mt.minimum_time(CASE1, ["z"], settling=False, mesh=COARSE, use_cache=False, lift_max=80.0)
    assert b.minimum_time < a.minimum_time


@settings(max_examples=6, deadline=None)
@given(w0=st.floats(8.0, 60.0), ratio=st.floats(3.0, 10.0))
def test_no_simulated_controller_settles_faster_than_the_bound(z_alone, w0, ratio):
    # The altitude alone is a lower bound for any manoeuvre: tilting only takes vertical
    # thrust away. Random LADRC altitude gains, Case 1 (lifts clipped to [0, 60 N]).
    r = simulate(1, "ladrc", z=ChannelTuning(w0=w0, wc=w0 / ratio, b0=1.0 / 8.0))
    ts = r.metrics["z"]["settling_time"]
    assert ts is None or not r.ok or ts >= z_alone.settling_time_bound


def test_the_inverse_question_recovers_the_lift_limit():
    L0 = 45.0
    fwd = mt.minimum_time(CASE1, ["z"], lift_max=L0, settling=False, mesh=COARSE, use_cache=False)
    L, tw = mt.lift_for_time(fwd.minimum_time, CASE1, ["z"], which="minimum-time", mesh=COARSE,
                             lift_range=(30.0, 90.0))
    assert L == pytest.approx(L0, rel=5e-3)
    v = VehicleParams()
    assert tw == pytest.approx(4 * L / ((v.vehicle_mass + v.load_mass) * v.g), rel=1e-12)


def test_the_direct_inverse_and_the_bisection_agree():
    # two independent paths: one NLP minimising the limit at a fixed time, and a bracket over
    # the forward bound (the altitude's arrival at rest by 1.25 s: 1.346 s at 60 N)
    kw = {"which": "minimum-time", "lift_range": (50.0, 120.0), "mesh": (20,)}
    a = mt.lift_for_time(1.25, CASE1, ["z"], **kw)
    b = mt.lift_for_time(1.25, CASE1, ["z"], method="bisection", **kw)
    assert a[0] == pytest.approx(b[0], rel=1e-2)
    assert 60.0 < a[0] < 120.0


def test_gravity_is_the_braking_limit_some_times_are_out_of_reach():
    # Even unlimited lift cannot brake faster than g: the arrival at 6 m from rest takes at
    # least 2 sqrt(... ) > sqrt(2 h / g) = 1.106 s whatever the lift: 1.0 s is out of reach.
    L, tw = mt.lift_for_time(1.0, CASE1, ["z"], which="minimum-time", mesh=(20,))
    assert math.isinf(L) and math.isinf(tw)


@pytest.mark.parametrize("kw, needle", [
    ({"channels": []}, "channels"),
    ({"channels": ["x"]}, "channels"),
    ({"channels": "z,roll"}, "channels"),
    ({"lift_max": 10.0}, "lift_max"),            # below hover
    ({"mesh": (2,)}, "mesh"),
    ({"mesh": "40"}, "mesh"),
    ({"settling": "yes"}, "settling"),
    ({"case": 9}, "case"),
    ({"guess": "pid"}, "guess"),
    ({"vehicle": VehicleParams(payload="suspended")}, "payload"),     # not the OCP's plant
])
def test_bad_input_is_one_line_naming_the_parameter(kw, needle):
    import quadadrc
    kw = {"case": CASE1} | kw
    with pytest.raises(InputError) as e:
        quadadrc.minimum_time(**kw)           # the top level's: it takes case numbers too
    msg = str(e.value)
    assert needle in msg and "\n" not in msg


def test_an_unreachable_attitude_is_refused_up_front():
    from quadadrc.analysis.studies.cases import CaseStudy
    from quadadrc.sim.references import ReferenceSet, Step
    cs = CaseStudy(9, "steep", ReferenceSet(z=Step(0.0), phi=Step(math.radians(88.0)),
                                            theta=Step(0.0), psi=Step(0.0)), 5.0, ("ladrc",))
    with pytest.raises(InputError, match="roll target 88 deg is not reachable"):
        mt._problem(cs, VehicleParams(), ("phi",), "minimum-time")


def test_an_ipopt_failure_is_a_result_that_says_so_with_its_last_iterate(monkeypatch):
    monkeypatch.setattr(mt, "T_MAX", 0.2)      # 6 m in 0.2 s: infeasible
    r = mt.minimum_time(CASE1, ["z"], settling=False, mesh=(20,), use_cache=False)
    assert not r.ok and not r.arrival.ok
    assert "IPOPT" in r.arrival.message and r.arrival.status != "Solve_Succeeded"
    assert np.all(np.isfinite(r.arrival.states)) and r.arrival.states.shape[1] == 12
    assert "NOT SOLVED" in repr(r)


def test_the_result_is_json_and_a_cached_solve_is_checked(tmp_path, monkeypatch):
    monkeypatch.setenv("QUADADRC_CACHE", str(tmp_path))
    a = mt.minimum_time(CASE1, ["z"], settling=False, mesh=mt.MESH[:1] + mt.MESH[1:2])
    d = json.loads(json.dumps(a.as_dict()))
    assert d["minimum_time"] == a.minimum_time and len(d["lifts"]) == len(a.lifts)
    assert d["settling_time_bound"] is None
    # default mesh: written to the cache, read back identical
    b = mt.minimum_time(CASE1, ["z"], settling=False)
    c = mt.minimum_time(CASE1, ["z"], settling=False)
    assert not b.cached and c.cached and c.minimum_time == b.minimum_time
    # a tampered entry (non-finite lifts) is not trusted: solved again
    f = next((tmp_path / "min_time").glob("*.json"))
    bad = json.loads(f.read_text())
    bad["lifts_N"][0][0] = float("nan")
    f.write_text(json.dumps(bad))
    e = mt.minimum_time(CASE1, ["z"], settling=False)
    assert not e.cached and e.minimum_time == pytest.approx(b.minimum_time, rel=1e-9)


def test_a_rotor_lag_slows_the_manoeuvre_and_keeps_its_rate_limit(z_alone):
    ideal = z_alone
    lag = mt.minimum_time(CASE1, ["z"], settling=False, mesh=COARSE, use_cache=False,
                          motor_tau=0.05, lift_rate_max=400.0)
    a = lag.arrival
    assert a.ok, a.message
    assert lag.minimum_time > ideal.minimum_time
    # the lifts are states: they start at the hover and move at most lift_rate_max
    v = VehicleParams()
    assert a.lifts[0] == pytest.approx(np.full(4, (v.vehicle_mass + v.load_mass) * v.g / 4),
                                       rel=0.05)
    L = a.states[:, 12:16]
    rate = np.abs(np.diff(L, axis=0)) / np.diff(a.t)[:, None]
    assert rate.max() <= 400.0 * (1 + 1e-6)
    assert a.commands is not None and a.commands.min() >= 0 and a.commands.max() <= 60.0
