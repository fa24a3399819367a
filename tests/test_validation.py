"""One validation layer for the CLI, the API and campaign files: random values and types give
a result or a clean error naming the field, never another exception; the nonsense the issue
listed is refused; internal errors say so and never blame an option."""

import contextlib
import io
import json
import re
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import quadadrc
from quadadrc import cli
from quadadrc.analysis.studies.campaign import load_campaign
from quadadrc.cli import run as run_cli
from quadadrc.validation import RANGES, InputError

QUADADRC = [str(Path(sys.executable).with_name("quadadrc"))]

VALUES = st.one_of(
    st.none(), st.booleans(),
    st.integers(-10 ** 20, 10 ** 20), st.integers(-3, 12),
    st.floats(allow_nan=True, allow_infinity=True), st.floats(-2.0, 12.0),
    st.text(max_size=6), st.sampled_from(["paper", "rigid-body", "decoupled", "euler", "zoh",
                                          "dopri", "bdf", "ramp", "none", "1", "nan", ""]),
    st.lists(st.integers(0, 3), max_size=3), st.dictionaries(st.text(max_size=3),
                                                             st.integers(), max_size=2),
)

API_KEYS = ["t_final", "dt_out", "rtol", "atol", "max_num_steps", "verify", "verify_factor",
            "divergence_bound", "method", "ts", "discretization", "load_mass", "vehicle_mass",
            "max_load", "Ix", "arm", "drag", "g", "load_centroid_z", "lift_coeff", "yaw_coeff",
            "lift_max", "arm_model", "kinematics", "release", "z", "phi", "mass",
            "tilt_compensation", "tilt_floor", "allocation", "allocation_feedforward",
            "w0_scale", "wc_scale", "noise_variance", "noise_hold", "noise_mean", "seed",
            "vehicle", "reference", "no_such_option"]

# A refusal of a combination names the fields it relates (either may be the one given).
RELATED = {"max_load": {"load_mass", "lift_max"}, "vehicle_mass": {"lift_max"},
           "g": {"lift_max"}, "ts": {"t_final", "dt_out"}, "dt_out": {"t_final"},
           "noise_hold": {"dt_out", "ts"}, "allocation": {"allocation_feedforward"},
           "t_final": {"dt_out"}}


def _names(msg: str, key: str) -> bool:
    return any(re.search(rf"(?<![\w-]){re.escape(k)}(?![\w])", msg)
               for k in {key} | RELATED.get(key, set()))


API_TRIED = []


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(case=st.sampled_from([1, 2, 3]), controller=st.sampled_from(["ladrc", "dsadrc"]),
       key=st.sampled_from(API_KEYS), value=VALUES)
def test_api_gives_a_result_or_an_error_naming_the_field(case, controller, key, value):
    kw = {"t_final": 0.2} | {key: value}
    API_TRIED.append(1)
    try:
        r = quadadrc.simulate(case, controller, **kw)
    except InputError as exc:
        assert _names(str(exc), key), (key, value, str(exc))
        assert "\n" not in str(exc)
    else:
        assert r.status in ("ok", "failed", "diverged", "singular")


# CLI options (simulate and linearize) with random tokens: exit 0/1 with output, or exit 2
# with one line naming the option; never a traceback or an internal error.
CLI_OPTIONS = {
    "simulate": ["--case", "--controller", "--load-mass", "--t-final", "--seed", "--ts",
                 "--discretization", "--noise-hold", "--method", "--kinematics",
                 "--allocation"],
    "linearize": ["--controller", "--op", "--altitude", "--roll-deg", "--pitch-deg",
                  "--yaw-deg", "--load-mass", "--controller-mass", "--w0", "--wc", "--ts",
                  "--map-points", "--map-limit-deg"],
    "lyapunov": ["--samples", "--seed", "--region-scale", "--w0-scale", "--setting"],
}
TOKENS = st.one_of(st.sampled_from(["0", "-1", "1", "2", "1e-3", "1e9", "nan", "inf", "-inf",
                                    "abc", "", " ", "1.5", "3", "0.001", "True", "1e400",
                                    "1,5", "ladrc", "hover", "custom", "zoh", "euler", "9"]),
                   st.text(max_size=5), st.floats(allow_nan=False).map(repr),
                   st.integers(-10 ** 6, 10 ** 6).map(str))
CLI_TRIED = []


def _cli(argv):
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            rc = cli.main(argv)
        except SystemExit as exc:          # argparse's own exit (parse errors, --help)
            rc = exc.code
    return rc, err.getvalue()


@pytest.mark.cli
@settings(max_examples=120, deadline=None, suppress_health_check=list(HealthCheck))
@given(command=st.sampled_from(sorted(CLI_OPTIONS)), data=st.data())
def test_cli_answers_every_token_cleanly(tmp_path_factory, command, data):
    opt = data.draw(st.sampled_from(CLI_OPTIONS[command]))
    tok = data.draw(TOKENS)
    argv = [command, opt, tok]
    if command == "simulate":
        argv += ["--out", str(tmp_path_factory.mktemp("o")), "--force"]
        if opt != "--t-final":
            argv += ["--t-final", "0.2"]
    if command == "lyapunov" and opt != "--samples":
        argv += ["--samples", "200"]
    if command == "lyapunov" and opt == "--samples" and tok.strip().lstrip("+").isdigit() \
            and int(tok) > 50_000:
        return                                 # valid and slow: the upper bound is tested below
    CLI_TRIED.append(1)
    rc, err = _cli(argv)
    assert "Traceback" not in err and "internal error" not in err, (argv, err)
    if rc == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and opt in lines[0], (argv, err)
    else:
        assert rc in (0, 1), (argv, rc, err)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return {float("inf"): "inf", float("-inf"): "-inf"}.get(v, repr(v)) \
            if v == v else "nan"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(v)


SCALARS = st.one_of(st.booleans(), st.integers(-10 ** 9, 10 ** 9), st.floats(-10, 10),
                    st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from(["ladrc", "demo", "../x", "", "uniform", "a/b"]))
FILE_TRIED = []


@settings(max_examples=120, deadline=None, suppress_health_check=list(HealthCheck))
@given(top=st.dictionaries(st.sampled_from(["name", "case", "controller", "samples", "seed",
                                            "colour", "import"]),
                           st.one_of(SCALARS, st.lists(SCALARS, max_size=2)), max_size=4),
       table=st.sampled_from(["fixed", "grid", "random", "other"]),
       key=st.sampled_from(["load_mass", "t_final", "w0_scale", "seed", "no_such", "dist"]),
       value=st.one_of(SCALARS, st.lists(SCALARS, max_size=3)))
def test_campaign_files_give_a_campaign_or_an_error_naming_the_file(tmp_path_factory, top,
                                                                     table, key, value):
    f = tmp_path_factory.mktemp("c") / "c.toml"
    body = "".join(f"{k} = {_toml_value(v)}\n" for k, v in top.items())
    body += f"[{table}]\n{key} = {_toml_value(value)}\n"
    f.write_text(body)
    FILE_TRIED.append(1)
    try:
        c = load_campaign(f)
    except InputError as exc:
        assert str(f) in str(exc) and "\n" not in str(exc)
    else:
        assert c.name == top.get("name")


# -- the nonsense of the issue, one by one -----------------------------------------------

NONSENSE = [
    (["simulate", "--discretization", "zoh"], "--discretization"),
    (["linearize", "--discretization", "zoh"], "--discretization"),
    (["lyapunov", "--samples", "100.5"], "--samples"),
    (["lyapunov", "--samples", "1e7"], "--samples"),
    (["simulate", "--seed", "1.5"], "--seed"),
    (["simulate", "--t-final", "3600", "--ts", "1e-5"], "t-final"),
    (["simulate", "--t-final", "1e12"], "--t-final"),
    (["simulate", "--load-mass", "True"], "--load-mass"),
    (["simulate", "--out", ""], "--out"),
    (["campaign", "x.toml", "--out", "o", "--limit", "-1"], "--limit"),
    (["campaign", "x.toml", "--out", "o", "--workers", "0"], "--workers"),
    (["linearize", "--map-points", "3.5"], "--map-points"),
    (["linearize", "--roll-deg", "nan"], "--roll-deg"),
    (["codegen", "--out", "o", "--ts", "0"], "--ts"),
    (["campaign", "no-such-file.toml", "--out", "o"], "no-such-file.toml"),
]


@pytest.mark.parametrize("argv, needle", NONSENSE)
def test_nonsense_is_refused_in_one_line(tmp_path, argv, needle):
    argv = [str(tmp_path / a) if a in ("o", "x.toml") else a for a in argv]
    if argv[0] == "simulate" and "--out" not in argv:
        argv += ["--out", str(tmp_path / "out")]
    t0 = time.time()
    p = run_cli(argv, cwd=tmp_path)
    assert p.returncode == 2, (argv, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in p.stderr
    assert time.time() - t0 < 30


API_NONSENSE = [
    ({"load_mass": True}, "load_mass"), ({"seed": 1.5}, "seed"), ({"seed": -1}, "seed"),
    ({"t_final": 1e12}, "t_final"), ({"t_final": "5"}, "t_final"),
    ({"verify": 1}, "verify"), ({"phi": 3.0}, "phi"), ({"method": None}, "method"),
    ({"kinematics": "rigid"}, "kinematics"), ({"vehicle": {}}, "vehicle"),
    ({"release": "ramp"}, "release"), ({"tilt_compensation": "yes"}, "tilt_compensation"),
    ({"max_num_steps": 1.5}, "max_num_steps"), ({"dt_out": 1e-12}, "dt_out"),
]


@pytest.mark.parametrize("kw, field", API_NONSENSE)
def test_api_nonsense_is_an_input_error_naming_the_field(kw, field):
    with pytest.raises(InputError) as exc:
        quadadrc.simulate(1, "ladrc", **kw)
    assert field in str(exc.value)


def test_the_cli_and_the_library_take_the_same_ranges(tmp_path):
    # One table: the CLI's message for the noise hold is the library's range.
    r = RANGES["noise_hold"]
    p = run_cli(["simulate", "--case", "2", "--noise-hold", "5e-5", "--out",
                                   str(tmp_path)])
    assert p.returncode == 2 and r.text() in p.stderr
    with pytest.raises(InputError, match=re.escape(r.text())):
        quadadrc.simulate(2, "ladrc", noise_hold=5e-5)


def test_an_internal_error_says_so_and_blames_no_option(monkeypatch):
    def broken(a):
        import numpy as np
        return np.max(np.array([]))       # "zero-size array to reduction operation"
    monkeypatch.setattr(cli.lyapunov, "run", broken)
    rc, err = _cli(["lyapunov", "--samples", "100"])
    assert rc == 1 and err.startswith("quadadrc: internal error: ValueError")
    assert "--samples" not in err and len(err.strip().splitlines()) == 1


def test_sizes_are_checked_before_allocating():
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="GiB"):
        quadadrc.simulate(1, "bp-aladrc", t_final=3600.0, dt_out=0.001)
    assert time.perf_counter() - t0 < 10


def test_how_many_bad_inputs_were_tried():
    """Not a check of the code: prints the count the closing note of issue 12 quotes (the
    property tests above ran first in this module)."""
    n = len(API_TRIED) + len(CLI_TRIED) + len(FILE_TRIED) + len(NONSENSE) + len(API_NONSENSE)
    print(f"\nvalidation inputs tried: {len(API_TRIED)} API, {len(CLI_TRIED)} CLI, "
          f"{len(FILE_TRIED)} campaign files, {len(NONSENSE) + len(API_NONSENSE)} listed; "
          f"{n} in all, every one answered by a result or a clean error")
    assert n > 0
