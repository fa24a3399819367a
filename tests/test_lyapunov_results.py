# The Lyapunov check's and the quadratic function's results are objects (frozen dataclasses
# with fixed fields, as_dict() for JSON and a short repr): as_dict() is the dict check() and
# quadratic() returned before, item access is the transitional form for one release, and
# `quadadrc lyapunov --json` prints as_dict().
import dataclasses
import json

import numpy as np
import pytest

from quadadrc.analysis import lyapunov as ly
from quadadrc.model.params import VehicleParams

# Read from the old code (analysis/lyapunov.py when check() and quadratic() returned dicts),
# in the order its dicts had them: the JSON's order.
CHECK_KEYS = ["setting", "samples", "seed", "controller", "kinematics", "allocation", "vehicle",
              "region", "sampler", "excluded_radius", "fraction_vdot_nonpositive",
              "fraction_claim_holds", "tolerance", "worst", "certified_level",
              "fraction_saturated", "unsaturated", "certified_level_note", "label",
              "samples_needed", "w0_scale"]
WORST_KEYS = ["state", "true_mass", "vdot", "claim_margin", "V"]
UNSAT_KEYS = ["samples", "fraction_vdot_nonpositive", "fraction_claim_holds",
              "worst_claim_margin"]
REGION_KEYS = ["kind", "e_z", "e_att", "rate_z", "rate_att", "obs_pos", "obs_rate", "obs_dist",
               "excluded", "true_mass_kg", "gains", "mass_estimate_kg"]
QUAD_HEAD = ["controller", "op", "state_names", "kinematics", "allocation", "vehicle", "exists",
             "max_real_part"]
# the old dict had "_plane_phi_theta" (numpy arrays for the figure) after max_real_part; the
# CLI left it out of its JSON, as as_dict() does
QUAD_KEYS = QUAD_HEAD + ["A", "P", "Q", "lyap_residual_relative", "P_min_eig", "roa_level",
                         "roa_samples", "roa_largest_error", "roa_largest_error_deg"]
QUAD_FIELDS_IF_P = ["A", "P", "Q", "lyap_residual_relative", "P_min_eig", "roa_level",
                    "roa_samples", "roa_largest_error", "plane_phi_theta"]

# What the old check("exact-observer", 100, 2, masses=(8, 9.5), tolerance=1e-8) returned
# (recorded before the change; the floats compared to 1e-9 relative).
RECORDED_REGION = ('{"kind": "box", "e_z": 0.5, "e_att": 0.175, "rate_z": 0.5, "rate_att": 0.5, '
                   '"obs_pos": 0.02, "obs_rate": 0.2, "obs_dist": 2.0, "excluded": 0.001, '
                   '"true_mass_kg": [8, 9.5], "gains": "[0.5, 2] x nominal", '
                   '"mass_estimate_kg": [5.0, 11.0]}')
RECORDED = {"setting": "exact-observer", "samples": 100, "seed": 2, "controller": "bp-aladrc",
            "kinematics": "paper", "allocation": "paper",
            "sampler": "uniform in the box (numpy PCG64)", "excluded_radius": 0.001,
            "fraction_vdot_nonpositive": 1.0, "fraction_claim_holds": 1.0, "tolerance": 1e-08,
            "fraction_saturated": 0.56,
            "certified_level_note": "largest c with every sample of V <= c passing (no "
                                    "violation: the largest V sampled)",
            "label": "sampled, not certified",
            "samples_needed": {"eps": 0.001, "beta": 0.001, "N": 6908}, "w0_scale": 1.0}
RECORDED_WORST = {"true_mass": 9.5, "vdot": -12.063610487292712,
                  "claim_margin": 3.2862601528904634e-13, "V": 1924.5688108819602}
RECORDED_LEVEL = 1924.5688108819602


@pytest.fixture(scope="module")
def res():
    return ly.check("exact-observer", 100, 2, masses=(8, 9.5), tolerance=1e-8)


@pytest.fixture(scope="module")
def full():
    # the full loop with a slow observer: violations
    return ly.check("full", samples=300, seed=1, w0_scale=0.2)


@pytest.fixture(scope="module")
def quad():
    return ly.quadratic(samples=200)


@pytest.fixture(scope="module")
def no_quad():
    # the rigid body at Case 1's final attitude, paper allocation: not stable, no P
    return ly.quadratic("bp-aladrc", op="case1-final", kinematics="rigid-body")


def _plain(x):
    """A field's value as the old dict held it."""
    if isinstance(x, ly.Region | VehicleParams):
        return dataclasses.asdict(x)
    if hasattr(x, "as_dict"):
        return x.as_dict()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, tuple):
        return list(x)
    return x


def test_check_as_dict_has_the_old_keys_in_order(res, full):
    for r in (res, full):
        d = r.as_dict()
        assert list(d) == CHECK_KEYS
        assert list(d["worst"]) == WORST_KEYS and list(d["unsaturated"]) == UNSAT_KEYS
        assert list(d["region"]) == REGION_KEYS
        assert list(d["samples_needed"]) == ["eps", "beta", "N"]
        assert list(d["worst"]["state"]) == list(r.worst.state)


def test_check_as_dict_is_what_the_old_code_returned(res):
    d = res.as_dict()
    assert {k: d[k] for k in RECORDED} == RECORDED
    assert json.dumps(d["region"]) == RECORDED_REGION       # 8 stays an int, as given
    assert d["vehicle"] == dataclasses.asdict(VehicleParams())
    assert {k: d["worst"][k] for k in RECORDED_WORST} == pytest.approx(RECORDED_WORST,
                                                                      rel=1e-9, abs=1e-12)
    assert d["certified_level"] == pytest.approx(RECORDED_LEVEL, rel=1e-9)
    assert d["unsaturated"]["samples"] == 44 and d["unsaturated"]["fraction_claim_holds"] == 1.0
    assert len(d["worst"]["state"]) == 21 and list(d["worst"]["state"])[:3] == ["x", "y", "z"]


def test_as_dict_is_plain_json(res, full, quad, no_quad):
    for r in (res, full, quad, no_quad):
        d = r.as_dict()
        # no tuples, arrays or NaN: the round trip gives the same dict
        assert json.loads(json.dumps(d, allow_nan=False)) == d
        assert r.as_dict() == d and r.as_dict() is not d     # a fresh dict each call


def test_attribute_access_equals_the_old_item_access(res, full):
    for r in (res, full):
        for k in CHECK_KEYS:
            if k != "region":
                assert _plain(getattr(r, k)) == r[k], k
        reg = r["region"]
        assert {k: reg[k] for k in dataclasses.asdict(r.region)} == dataclasses.asdict(r.region)
        assert reg["true_mass_kg"] == list(r.true_masses_kg)
        assert reg["mass_estimate_kg"] == list(r.mass_estimate_kg)
        assert reg["gains"] == "[%g, %g] x nominal" % r.gain_bounds
        for k in WORST_KEYS:
            assert getattr(r.worst, k) == r["worst"][k] == r.worst[k]
        for k in UNSAT_KEYS:
            assert getattr(r.unsaturated, k) == r["unsaturated"][k]
        assert r.samples_needed.N == r["samples_needed"]["N"] == ly.samples_needed(1e-3, 1e-3)


def test_quadratic_attribute_access_and_optional_fields(quad, no_quad):
    assert quad.exists and list(quad.as_dict()) == QUAD_KEYS
    for k in QUAD_KEYS:
        assert _plain(getattr(quad, k)) == quad[k], k
    assert all(getattr(quad, f) is not None for f in QUAD_FIELDS_IF_P)
    assert quad.P is not None and not quad.P.flags.writeable     # frozen, its matrices too
    # without a P the fields are there, None, and the keys are left out as before
    assert no_quad.exists is False and no_quad.max_real_part > 0
    assert list(no_quad.as_dict()) == QUAD_HEAD
    assert all(getattr(no_quad, f) is None for f in QUAD_FIELDS_IF_P)
    assert no_quad.roa_largest_error_deg is None
    assert no_quad.get("P") is None and "P" not in no_quad
    with pytest.raises(KeyError):
        no_quad["P"]
    for k in QUAD_HEAD:
        assert _plain(getattr(no_quad, k)) == no_quad[k], k


def test_quadratic_degrees_and_the_old_private_key(quad):
    e, d = quad.roa_largest_error, quad.roa_largest_error_deg
    assert e is not None and d is not None and list(d) == ["z", "phi", "theta", "psi"]
    assert d["z"] == e["z"] and d["phi"] == pytest.approx(e["phi"] * 180 / np.pi, rel=1e-15)
    G, ok, Ps = quad["_plane_phi_theta"]                  # the old dict's figure data
    assert quad["_plane_phi_theta"] is quad.plane_phi_theta and G.shape[1] == 2
    assert ok.shape == (G.shape[0],) and Ps.shape == (2, 2)
    assert "_plane_phi_theta" not in quad.as_dict()


def test_transitional_mapping_access(res):
    assert dict(res) == res.as_dict() and list(res) == list(res.keys()) == CHECK_KEYS
    assert "worst" in res and "violations" not in res
    assert res.get("label") == "sampled, not certified" and res.get("nope", 3) == 3
    with pytest.raises(KeyError):
        res["nope"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.samples = 1
    with pytest.raises(TypeError):
        res["quadratic"] = {}


def test_repr_is_short_and_says_the_verdict(res, full, quad, no_quad):
    text = repr(res)
    assert len(text.splitlines()) < 20 and len(text) < 1500
    assert "verdict: the claim holds on every sample" in text and "100 samples" in text
    assert res.holds and res.violations == 0 and "(0 violations)" in text
    # the full setting: violations, counted
    n_bad = round(full.samples * (1 - full["fraction_claim_holds"]))
    assert 0 < full.violations == n_bad < full.samples and not full.holds
    text = repr(full)
    assert len(text.splitlines()) < 20 and len(text) < 1500      # not the 250 worst states
    assert f"verdict: the claim fails on {n_bad} of {full.samples} samples" in text
    assert f"V' = {full.worst.vdot:.4g}" in text and len(repr(full.worst)) < 300
    for q, says in ((quad, "verdict: a quadratic Lyapunov function exists"),
                    (no_quad, "none exists: the linearised loop is not asymptotically stable")):
        text = repr(q)
        assert len(text.splitlines()) < 20 and len(text) < 1000 and says in text


def test_no_unsaturated_sample(res):
    r = dataclasses.replace(res, unsaturated=ly.UnsaturatedSummary(0, None, None, None))
    assert r.as_dict()["unsaturated"] == {"samples": 0, "fraction_vdot_nonpositive": None,
                                          "fraction_claim_holds": None,
                                          "worst_claim_margin": None}
    assert "unsaturated: none" in repr(r) and r.as_dict()["setting"] == res.setting


def test_the_top_level_function_returns_the_object():
    import quadadrc
    r = quadadrc.lyapunov("exact-observer", samples=50, masses=(8.0,))
    assert isinstance(r, ly.LyapunovCheck) and r.true_masses_kg == (8.0,)
    assert r["region"]["true_mass_kg"] == [8.0]


@pytest.mark.cli
def test_cli_json_is_as_dict():
    from quadadrc.cli import run
    p = run(["lyapunov", "--json", "--samples", "150", "--seed", "5"])
    assert p.returncode == 0, p.stderr
    res = ly.check("exact-observer", 150, 5, ly.Region(kind="box").scaled(1.0))
    q = ly.quadratic("bp-aladrc")
    expected = res.as_dict() | {"quadratic": q.as_dict()}
    assert p.stdout == json.dumps(expected, indent=2) + "\n"          # byte for byte
    out = json.loads(p.stdout)
    assert list(out) == CHECK_KEYS + ["quadratic"] and list(out["quadratic"]) == QUAD_KEYS
    assert out["seed"] == res.seed == 5 and out["samples"] == res.samples
    assert out["worst"]["vdot"] == res.worst.vdot and out["quadratic"]["P"] == q["P"]


@pytest.mark.cli
def test_cli_text_reads_the_attributes():
    from quadadrc.cli import run
    p = run(["lyapunov", "--setting", "full", "--samples", "100", "--seed", "2",
             "--w0-scale", "0.2"])
    assert p.returncode == 0, p.stderr
    r = ly.check("full", 100, 2, w0_scale=0.2)
    lines = p.stdout.splitlines()
    assert len(lines) == 5
    assert lines[0].startswith(f"full: {r.samples} samples ({r.sampler}, seed 2), {r.label}")
    assert f"on {100 * r.fraction_claim_holds:.2f} %" in lines[1]
    assert f"V' = {r.worst.vdot:.4g}, claim margin {r.worst.claim_margin:.4g}" in lines[2]
    assert lines[3].startswith(f"  {r.samples_needed.N} samples")
    assert "P > 0" in lines[4]


# -- bad input of check / lyapunov: an InputError naming the parameter, before any sampling

@pytest.mark.parametrize("tolerance, says", [
    (float("nan"), "tolerance = nan is not finite; allowed range [0, 0.001]"),
    (-1.0, "tolerance = -1 is out of range; allowed range [0, 0.001]"),
    (1e9, "tolerance = 1e+09 is out of range; allowed range [0, 0.001]"),
    (True, "tolerance = True is not a number"),
])
def test_the_tolerance_is_checked_not_followed_by_the_verdict(tolerance, says):
    import quadadrc
    from quadadrc.validation import InputError
    with pytest.raises(InputError) as e:
        quadadrc.lyapunov(samples=100, tolerance=tolerance)
    assert says in str(e.value)


def test_a_tolerance_in_range_is_kept():
    r = ly.check("exact-observer", samples=20, masses=(8.0,), tolerance=1e-6)
    assert r.tolerance == 1e-6 and r.as_dict()["tolerance"] == 1e-6


@pytest.mark.parametrize("region", [5, {"z": 1}, "box"])
def test_a_region_that_is_not_a_region_is_refused_naming_it(region):
    import quadadrc
    from quadadrc.validation import InputError
    with pytest.raises(InputError, match=r"^region = .* is not allowed; allowed: a "
                                         r"quadadrc\.analysis\.lyapunov\.Region"):
        quadadrc.lyapunov(samples=50, region=region)


@pytest.mark.parametrize("masses, says", [
    ([], "masses = [] is empty; allowed: a non-empty sequence of true masses in [5, 11] kg"),
    (5, "masses = 5 is not allowed; allowed: a non-empty sequence of true masses in [5, 11]"),
    ("8", "masses = '8' is not allowed"),
    ([3.0], "masses[0] = 3 is out of range; allowed range [5, 11] kg"),
    ([8.0, "x"], "masses[1] = 'x' is not a number; allowed range [5, 11] kg"),
    ([8.0, float("nan")], "masses[1] = nan is not finite"),
])
def test_bad_masses_are_refused_naming_masses(masses, says):
    import quadadrc
    from quadadrc.validation import InputError
    with pytest.raises(InputError) as e:
        quadadrc.lyapunov(samples=50, masses=masses)
    assert says in str(e.value) and "\n" not in str(e.value)


def test_masses_as_a_list_or_an_array_are_taken_as_floats():
    r = ly.check("exact-observer", samples=20, masses=np.array([8, 9]))
    assert r.true_masses_kg == (8.0, 9.0) and json.dumps(r.as_dict())
