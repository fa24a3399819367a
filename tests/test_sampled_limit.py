"""The sampled-data stability limit (max w0 Ts) against the Jury test of one decoupled LESO +
PD channel on a double integrator, computed here without the toolkit: the channel's five
states stepped by hand (zero-order-hold plant, forward-Euler or current-estimator ZOH LESO),
the characteristic polynomial by Faddeev-LeVerrier, stability by the Schur-Cohn-Jury
reduction (no eigenvalues), and the limit by bisection on that criterion.

Drag is set to zero so that every channel at hover is exactly b / s^2; the plant gain b is
the one the continuous linearisation reads (a different path from the sampled step)."""

from __future__ import annotations

import json
import math
from fractions import Fraction

import numpy as np
import pytest

from quadadrc.analysis.linear import analyse, sampled_limit
from quadadrc.cli import main

# The controller's tuning, as a tuning file gives it: phi with its own ratio (10) and a b0
# twice the plant's; the other channels slow enough to stay stable at Ts = 0.1 s.
TUNING = {"format": "quadadrc-tuning/1", "channels": {
    "z": {"w0": 4.0, "wc": 1.0, "b0": 1.0}, "phi": {"w0": 40.0, "wc": 4.0, "b0": 0.3},
    "theta": {"w0": 4.0, "wc": 1.0, "b0": 0.15}, "psi": {"w0": 4.0, "wc": 1.0, "b0": 1.0}}}
DEFAULT_PHI = (20.0, 4.0, 0.15)            # the toolkit's default roll tuning (w0, wc, b0)


def _channel_matrix(w0ts: float, ratio: float, b_over_b0: float, disc: str) -> np.ndarray:
    """x[k+1] = M x[k] of x = (y, y', z1, z2, z3) for Ts = 1 (the loop depends on w0 Ts,
    wc Ts and b/b0 only), u = (-kp z1 - kd z2 - z3) / b0 at the reference 0."""
    w0, wc, ts, b0 = w0ts, w0ts / ratio, 1.0, 1.0
    b = b_over_b0 * b0
    kp, kd = wc ** 2, 2 * wc
    Phi = np.array([[1.0, ts, ts ** 2 / 2], [0.0, 1.0, ts], [0.0, 0.0, 1.0]])
    Gam = b0 * np.array([ts ** 2 / 2, ts, 0.0])
    C = np.array([1.0, 0.0, 0.0])
    if disc == "zoh":
        # Current-estimator gains placing (I - Lc C) Phi at (z - exp(-w0 Ts))^3: the map
        # Lc -> characteristic polynomial is affine, solved from four evaluations.
        target = np.poly([math.exp(-w0 * ts)] * 3)[1:]

        def cp(Lc):
            return np.array(_charpoly((np.eye(3) - np.outer(Lc, C)) @ Phi)[1:], float)
        base = cp(np.zeros(3))
        J = np.column_stack([cp(e) - base for e in np.eye(3)])
        Lc = np.linalg.solve(J, target - base)

    def step(x):
        y, v, z = x[0], x[1], x[2:]
        if disc == "euler":
            u = (-kp * z[0] - kd * z[1] - z[2]) / b0
            e = y - z[0]
            z_next = z + ts * np.array([z[1] + 3 * w0 * e, z[2] + 3 * w0 ** 2 * e + b0 * u,
                                        w0 ** 3 * e])
        else:
            zc = z + Lc * (y - z[0])
            u = (-kp * zc[0] - kd * zc[1] - zc[2]) / b0
            z_next = Phi @ zc + Gam * u
        return np.r_[y + ts * v + ts ** 2 / 2 * b * u, v + ts * b * u, z_next]

    return np.column_stack([step(e) for e in np.eye(5)])


def _charpoly(M) -> list:
    """det(zI - M), highest power first, by Faddeev-LeVerrier (traces, no eigenvalues), in
    exact rational arithmetic on the matrix's floats: near w0 Ts = 0 every root is close to
    1, where rounded coefficients would no longer tell inside from outside."""
    A = [[Fraction(float(v)) for v in row] for row in np.asarray(M)]
    n = len(A)
    c = [Fraction(1)]
    Mk = [[Fraction(0)] * n for _ in range(n)]
    for k in range(1, n + 1):
        S = [[Mk[i][j] + (c[-1] if i == j else 0) for j in range(n)] for i in range(n)]
        Mk = [[sum(A[i][m] * S[m][j] for m in range(n)) for j in range(n)] for i in range(n)]
        c.append(-sum(Mk[i][i] for i in range(n)) / k)
    return c


def _jury_stable(c) -> bool:
    """Every root of the real polynomial c (highest first) inside the unit circle: the
    Schur-Cohn-Jury reduction, |a_n| < |a_0| at every step (exact for exact c)."""
    a = list(c)
    while len(a) > 1:
        if abs(a[-1]) >= abs(a[0]):
            return False
        a = [a[0] * a[i] - a[-1] * a[len(a) - 1 - i] for i in range(len(a) - 1)]
    return True


def _stable(w0ts, ratio, bb0, disc) -> bool:
    return _jury_stable(_charpoly(_channel_matrix(w0ts, ratio, bb0, disc)))


def _jury_limit(ratio, bb0, disc, lo, hi):
    """(status, limit) over [lo, hi] as the toolkit defines them, by bisection to 1e-7."""
    if _stable(hi, ratio, bb0, disc):
        return "stable in the allowed range", None
    if not _stable(lo, ratio, bb0, disc):
        return "unstable in the allowed range", None
    a, b = lo, hi
    while b - a > 1e-7 * b:
        m = 0.5 * (a + b)
        a, b = (m, b) if _stable(m, ratio, bb0, disc) else (a, m)
    return "found", a


def test_the_hand_made_channel_is_right_where_it_is_known():
    # The continuous limit: w0 Ts -> 0 is stable; the Euler observer alone becomes unstable
    # at w0 Ts = 2 (its error poles 1 - w0 Ts triple), so the loop's limit lies below 2.
    assert _stable(0.01, 5.0, 1.0, "euler") and _stable(0.01, 5.0, 1.0, "zoh")
    assert not _stable(2.0, 5.0, 1.0, "euler")
    # Jury against the eigenvalues on a few points (the criterion, not the limit, is tested)
    for w in (0.3, 0.8, 0.9, 3.0):
        for disc in ("euler", "zoh"):
            M = _channel_matrix(w, 5.0, 1.0, disc)
            assert _stable(w, 5.0, 1.0, disc) == (np.abs(np.linalg.eigvals(M)).max() < 1)


@pytest.mark.slow
@pytest.mark.parametrize("ts", [0.001, 0.01, 0.1])
@pytest.mark.parametrize("with_file", [False, True])
def test_limit_is_the_jury_limit_of_the_channel(tmp_path, ts, with_file):
    kw = {"drag": 0.0}
    if with_file:
        (tmp_path / "t.json").write_text(json.dumps(TUNING))
        kw["tuning"] = str(tmp_path / "t.json")
        w0, wc, b0 = (TUNING["channels"]["phi"][k] for k in ("w0", "wc", "b0"))
    else:
        w0, wc, b0 = DEFAULT_PHI
    b = analyse("ladrc", "hover", **kw)["channels"]["phi"]["b"]
    assert b == pytest.approx(0.15, rel=1e-9)
    lim = sampled_limit("ladrc", "phi", ts, "euler", **kw)
    # the controller's own ratio and b0, not the vehicle's defaults
    assert lim.ratio == pytest.approx(w0 / wc) and lim.b0 == pytest.approx(b0)
    # the bracket is what the allowed bandwidths reach at this Ts
    assert lim.searched == pytest.approx((ts * max(1e-3, 1e-3 * w0 / wc),
                                          ts * min(1e3, 1e3 * w0 / wc)))
    status, expected = _jury_limit(w0 / wc, b / b0, "euler", *lim.searched)
    if not with_file and ts == 0.1:
        # the default altitude and yaw observers (w0 15: w0 Ts 1.5) are unstable at 10 Hz,
        # by the same test; so is the whole loop, whatever the roll bandwidth
        assert not _stable(1.5, 5.0, 1.0, "euler")
        assert lim.status == "unstable in the allowed range" and lim.w0_ts is None
        return
    assert lim.status == status == "found"
    assert lim.w0_ts == pytest.approx(expected, abs=lim.resolution + 1e-6)


def test_a_limit_beyond_the_allowed_bandwidths_is_none_within_the_range():
    # ZOH at 1 kHz: the limit (wc Ts about 1, w0 Ts about 5) would need w0 of about 5000
    lim = sampled_limit("ladrc", "phi", 0.001, "zoh", drag=0.0)
    status, _ = _jury_limit(5.0, 1.0, "zoh", *lim.searched)
    assert lim.searched[1] == pytest.approx(1.0)
    assert lim.status == status == "stable in the allowed range" and lim.w0_ts is None
    assert _jury_limit(5.0, 1.0, "zoh", 0.01, 50.0)[1] > 4.0          # it lies beyond


@pytest.mark.cli
def test_cli_linearize_ts_at_1khz_and_with_a_tuning_file(tmp_path, capsys):
    assert main(["linearize", "--controller", "ladrc", "--op", "hover", "--ts", "0.001"]) == 0
    out = capsys.readouterr().out
    assert "0.838" in out and "w0 =" not in out
    (tmp_path / "t.json").write_text(json.dumps(TUNING))
    assert main(["linearize", "--ts", "0.01", "--tuning", str(tmp_path / "t.json"),
                 "--json"]) == 0
    search = json.loads(capsys.readouterr().out)["channels"]["phi"]["max_stable_w0_ts_search"]
    assert search["ratio"] == pytest.approx(10.0) and search["b0"] == pytest.approx(0.3)


@pytest.mark.parametrize("ts", [0.01, 0.1])
def test_a_controller_object_s_own_tuning_is_the_one_searched(tmp_path, ts):
    """The same tuning (roll at ratio 10, b0 0.3) given as a controller object, as its closed
    loop and as a tuning file: one limit, the Jury test's, and analyse reports it too."""
    import quadadrc
    from quadadrc.analysis.studies.cases import prepare
    from quadadrc.controllers import ChannelTuning
    tuned = {ch: ChannelTuning(**v) for ch, v in TUNING["channels"].items()}
    obj = quadadrc.controller("ladrc", **tuned)
    (tmp_path / "t.json").write_text(json.dumps(TUNING))
    cl = prepare(1, obj, drag=0.0).closed_loop
    by_object = sampled_limit(obj, "phi", ts, "euler", drag=0.0)
    by_loop = sampled_limit(cl, "phi", ts, "euler")
    by_file = sampled_limit("ladrc", "phi", ts, "euler", drag=0.0, tuning=str(tmp_path / "t.json"))
    assert by_object == by_loop == by_file
    assert by_object.ratio == pytest.approx(10.0) and by_object.b0 == pytest.approx(0.3)
    status, expected = _jury_limit(10.0, 0.15 / 0.3, "euler", *by_object.searched)
    assert by_object.status == status == "found"
    assert by_object.w0_ts == pytest.approx(expected, abs=by_object.resolution + 1e-6)
    a = analyse(cl, ts=ts)
    assert a.sampled["phi"].limit == by_loop
    assert a["channels"]["phi"]["max_stable_w0_ts"] == by_loop.w0_ts     # the dict form


def test_a_closed_loop_is_analysed_as_built_and_refuses_overrides():
    from quadadrc.analysis.linear import LinearAnalysis, linear_model
    from quadadrc.analysis.studies.cases import prepare
    from quadadrc.validation import InputError
    cl = prepare(1, "ladrc", load_mass=2.0).closed_loop
    a = analyse(cl)
    assert isinstance(a, LinearAnalysis) and a.vehicle["load_mass"] == 2.0
    assert a.as_dict() == json.loads(json.dumps(analyse("ladrc", load_mass=2.0).as_dict()))
    assert "ladrc at 'hover'" in repr(a) and len(repr(a).splitlines()) < 10
    with pytest.raises(InputError, match="load_mass given with a ClosedLoop"):
        linear_model(cl, load_mass=3.0)
