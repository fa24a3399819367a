# The non-editable install: build a wheel, install it into an empty target folder and use it
# from there (not from the source tree).
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.cli


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    tmp = tmp_path_factory.mktemp("wheel")
    p = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                        "--no-build-isolation", "-v", "-w", str(tmp / "dist"), root],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-3000:]
    (tmp / "build.log").write_text(p.stdout + p.stderr)
    wheel = next((tmp / "dist").glob("quadadrc-*.whl"))
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                    str(tmp / "site"), str(wheel)], check=True)
    return tmp


def test_wheel_imports_from_target_and_has_templates(installed):
    code = ("import quadadrc, quadadrc.model, quadadrc.sim, quadadrc.analysis, "
            "quadadrc.reports, quadadrc.controllers, importlib.resources as r;"
            "print(quadadrc.__file__);"
            "print(r.files('quadadrc.reports').joinpath('templates/report.html').is_file())")
    env = dict(os.environ, PYTHONPATH=str(installed / "site"))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       cwd=str(installed), check=True)
    path, has_tpl = p.stdout.split()
    assert path.startswith(str(installed / "site")) and has_tpl == "True"


def test_wheel_has_no_top_level_model_package(installed):
    tops = sorted(p.name for p in (installed / "site").iterdir() if not p.name.endswith("-info"))
    assert tops == ["bin", "quadadrc"] or tops == ["quadadrc"]


def test_wheel_simulates(installed):
    code = ("import quadadrc; r = quadadrc.simulate(1, 'ladrc', t_final=1.0); print(r.status)")
    env = dict(os.environ, PYTHONPATH=str(installed / "site"))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       cwd=str(installed), check=True)
    assert p.stdout.strip() == "ok"


def test_the_build_prints_no_warning_of_the_project_s_own(installed):
    # setuptools' warnings about this project's configuration (the licence's table form,
    # which stops building after 2027-02-18; data folders it would skip as packages)
    log = (installed / "build.log").read_text()
    assert "BuildBackendWarning" not in log and "SetuptoolsDeprecationWarning" not in log, \
        [ln for ln in log.splitlines() if "Warning" in ln][:5]
    import zipfile
    wheel = next((installed / "dist").glob("quadadrc-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for f in ("quadadrc/reports/templates/report.html", "quadadrc/reports/data/campaign_demo.toml",
              "quadadrc/reports/data/adaptive_rates.json"):
        assert f in names
    assert any(n.endswith("licenses/LICENSE") for n in names)
