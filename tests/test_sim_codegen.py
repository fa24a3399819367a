# The generated C controller, compiled with the system C compiler, against the Python
# sampled-data simulation it was generated from.
import shutil
import subprocess

import numpy as np
import pytest

from quadadrc.analysis.studies.cases import simulate
from quadadrc.outdir import OutputDir
from quadadrc.sim.codegen import generate

CC = shutil.which("cc") or shutil.which("gcc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler on this machine")


@pytest.mark.slow
@pytest.mark.parametrize("name, disc, alloc", [("bp-aladrc", "euler", "paper"),
                                               ("ladrc", "zoh", "paper"),
                                               ("dsadrc", "euler", "decoupled")])
def test_generated_c_reproduces_the_python_controller(tmp_path, name, disc, alloc):
    ts = 0.002
    info = generate(name, OutputDir(tmp_path), ts, disc, allocation=alloc)
    assert info["n_states"] > 0 and info["allocation"] == alloc
    exe = tmp_path / "replay"
    subprocess.run([CC, "-O2", "-std=c99", "-o", str(exe), str(tmp_path / "replay.c"),
                    str(tmp_path / "quadadrc_controller.c"), "-lm"], check=True)
    # the decoupled controller flies the rigid body (its step does not depend on the plant)
    kin = "rigid-body" if alloc == "decoupled" else "paper"
    r = simulate(1, name, t_final=2.0, ts=ts, discretization=disc, kinematics=kin,
                 allocation=alloc)
    n = len(r.t) - 1
    chans = ("z", "phi", "theta", "psi")
    Y = np.column_stack([r[c][:n] for c in chans])
    R = np.column_stack([r[f"{c}_ref{s}"][:n] for s in ("", "_dot", "_ddot") for c in chans])
    lines = "\n".join(" ".join(repr(float(v)) for v in row)
                      for row in np.column_stack([Y, R, r.t[:n]]))
    out = subprocess.run([str(exe)], input=lines + "\n", capture_output=True, text=True,
                         check=True).stdout
    C = np.array([[float(v) for v in ln.split()] for ln in out.strip().splitlines()])
    assert C.shape == (n, 8)
    expected = np.column_stack([r[c][:n] for c in ("L1", "L2", "L3", "L4")]
                               + [r[f"u_{c}"][:n] for c in chans])
    scale = np.maximum(1.0, np.abs(expected).max(axis=0))
    assert np.abs(C - expected).max(axis=0).max() <= 1e-12 * scale.max()
    # the lifts do saturate in this run, so the saturation path is exercised
    assert C[:, :4].max() == pytest.approx(60.0) and C[:, :4].min() == pytest.approx(0.0)


def test_example_main_compiles_and_runs(tmp_path):
    generate("ladrc", OutputDir(tmp_path), 0.001, "euler")
    exe = tmp_path / "example"
    subprocess.run([CC, "-O2", "-std=c99", "-o", str(exe), str(tmp_path / "main.c"),
                    str(tmp_path / "quadadrc_controller.c"), "-lm"], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    lifts = [float(v) for v in out.split(":")[1].split()[:4]]
    assert lifts == pytest.approx([8.0 * 9.8 / 4] * 4, rel=1e-9)   # hover: m g / 4 each


def test_a_closed_loop_object_is_generated_and_exported_as_built(tmp_path):
    import quadadrc
    from quadadrc.analysis.nlsys import to_nlsys
    from quadadrc.analysis.studies.cases import prepare
    from quadadrc.validation import InputError
    cl = prepare(1, "ladrc", load_mass=2.0).closed_loop
    a = generate(cl, OutputDir(tmp_path / "a"), 0.01)
    b = generate("ladrc", OutputDir(tmp_path / "b"), 0.01, load_mass=2.0)
    assert a["n_states"] == b["n_states"]
    for f in ("quadadrc_data.h", "quadadrc_controller.c"):     # the same numbers written in
        assert (tmp_path / "a" / f).read_text() == (tmp_path / "b" / f).read_text()
    sys_ = to_nlsys(cl)
    assert sys_.nstates == cl.n_states and sys_.name == quadadrc.to_nlsys("ladrc").name
    with pytest.raises(InputError, match="load_mass given with a ClosedLoop"):
        generate(cl, OutputDir(tmp_path / "c"), 0.01, load_mass=3.0)
    with pytest.raises(InputError, match="load_mass given with a ClosedLoop"):
        to_nlsys(cl, load_mass=3.0)


# -- bad input to generate (probe findings 1-4): an InputError before any file is written ---

@pytest.mark.parametrize("ts", [float("nan"), 5.0, -1.0, 0, True, "0.01", None])
def test_generate_refuses_a_sample_time_out_of_the_cli_range(tmp_path, ts):
    from quadadrc.validation import InputError
    with pytest.raises(InputError, match=r"^ts = .*allowed range \[1e-05, 1\] s"):
        generate("ladrc", OutputDir(tmp_path / "o"), ts)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("disc", ["rk4", None, 1, "EULER"])
def test_generate_refuses_an_unknown_discretization(tmp_path, disc):
    from quadadrc.validation import InputError
    with pytest.raises(InputError, match=r"^discretization = .*allowed: 'euler', 'zoh'"):
        generate("ladrc", OutputDir(tmp_path / "o"), 0.01, disc)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("kw, match", [
    ({"t_final": 3}, r"^t_final is a simulator setting; generate does not integrate"),
    ({"drop_time": 3}, r"^drop_time does nothing in generate"),
    ({"reference": None}, r"^reference does nothing in generate"),
    ({"wind_speed": 3.0}, r"^wind_speed is a held input"),
    ({"noise_variance": 1.0}, r"^noise_variance is a held input"),
    ({"case": 2}, r"^case is not an override of generate"),
])
def test_generate_refuses_overrides_that_do_nothing_in_the_step(tmp_path, kw, match):
    from quadadrc.validation import InputError
    with pytest.raises(InputError, match=match):
        generate("ladrc", OutputDir(tmp_path / "o"), 0.01, **kw)
    assert not (tmp_path / "o").exists()


def test_generate_takes_a_path_and_refuses_what_is_not_a_folder(tmp_path):
    from quadadrc.validation import InputError
    info = generate("ladrc", str(tmp_path / "s"), 0.01)
    assert (tmp_path / "s" / "quadadrc_data.h").is_file() and info["n_states"] == 12
    generate("ladrc", tmp_path / "p", 0.01)
    assert (tmp_path / "p" / "README.md").is_file()
    for bad in (None, 5, b"/tmp/x", ["x"]):
        with pytest.raises(InputError, match=r"^out = .*allowed: an OutputDir, a str"):
            generate("ladrc", bad, 0.01)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "main.c").write_text("mine")
    with pytest.raises(InputError, match=r"exists and was not written by quadadrc; move it"):
        generate("ladrc", str(tmp_path / "mine"), 0.01)
    assert (tmp_path / "mine" / "main.c").read_text() == "mine"


def test_generate_into_a_folder_that_cannot_be_made_is_an_input_error():
    from quadadrc.validation import InputError
    with pytest.raises(InputError, match=r"^--out /proc/quadadrc-nope: the folder .* cannot be "
                                         r"created"):
        generate("ladrc", OutputDir("/proc/quadadrc-nope"), 0.01)
