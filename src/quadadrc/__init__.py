"""quadadrc: CasADi symbolic modelling, simulation and analysis of ADRC-family controllers for
a quadrotor whose load mass changes in flight (reproduction and audit of BP-ALADRC, Gao et al.,
Appl. Sci. 2022, 12, 12698).

The top level:

- :func:`simulate` a case study with a controller (a name or an object) or a closed loop;
- :func:`prepare`: the run ``simulate`` integrates, built and not run (a ``PreparedRun``);
- :func:`closed_loop`: the loop ``simulate`` runs, built once, to simulate, linearise or check
  as it is (``simulate(loop)``);
- :func:`linearize` the closed loop at an operating point (a ``control.StateSpace``);
- :func:`lyapunov`: sample the paper's Lyapunov claim for the adaptive laws;
- :func:`campaign`: many scenarios (a grid, Monte Carlo) in parallel, resumable;
- :func:`to_nlsys`: the closed loop or the plant as a python-control ``NonlinearIOSystem``;
- :func:`tune`: w0, wc, b0 from a settling time (or bandwidth) and a phase margin per
  channel, or robust altitude tuning (``quadadrc tune``, its options as keywords);
- :func:`loop_transfer`: one channel's open loop at an operating point, a named
  ``control.StateSpace`` for ``control.margin`` and ``control.bode_plot``
  (:class:`OperatingPoint` takes degrees by keyword: ``roll_deg=20``);
- :func:`compare`: a case's controllers side by side and the paper's claims graded on them
  (what ``quadadrc simulate --controller all`` writes);
- :func:`minimum_time`: what the physics allows, the time-optimal manoeuvre of the plant
  alone under its lift limits (no controller settles faster; ``quadadrc limits``);
- :func:`controller` objects by name, :func:`register_controller` for a user's own class;
- :class:`VehicleParams` (and :class:`LoadRelease`), :class:`SimResult`, :class:`CaseStudy`
  (a case of one's own; the paper's are ``quadadrc.analysis.studies.cases.CASES``, which
  the functions here take by number).

Examples
--------
>>> import quadadrc
>>> r = quadadrc.simulate(1, "ladrc", t_final=3.0)
>>> r.status, r.metrics["z"]["settling_time"] < 3.0
('ok', True)
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

__all__ = ["__version__", "simulate", "prepare", "closed_loop", "minimum_time", "linearize",
           "lyapunov", "campaign", "tune",
           "loop_transfer", "compare", "controller", "register_controller", "to_nlsys",
           "VehicleParams", "LoadRelease", "CaseStudy", "SimResult", "OperatingPoint"]

# Loaded on first use: `import quadadrc` stays cheap and the CLI can report bad input before
# CasADi loads. A name is its module's attribute of the same name, or (module, attribute).
_WHERE: dict[str, str | tuple[str, str]] = {
    "minimum_time": "analysis.min_time",
    "simulate": "analysis.studies.cases", "prepare": "analysis.studies.cases",
    "closed_loop": "analysis.studies.cases", "SimResult": "sim.result",
    "VehicleParams": "model.params", "CaseStudy": "sim.case_study",
    "LoadRelease": "model.params", "linearize": "analysis.linear",
    "lyapunov": "analysis.lyapunov", "campaign": "analysis.studies.campaign",
    "tune": "analysis.spec_tuning",
    "controller": "controllers", "register_controller": "controllers",
    "to_nlsys": "analysis.nlsys", "OperatingPoint": "sim.trim",
    "loop_transfer": ("analysis.linear", "channel_loop"),
    "compare": "analysis.studies.comparison"}
# Functions of the layers below that take a case object: here they take the paper's case
# numbers too (the default case when their own has none).
_CASE_NUMBERS = {"minimum_time": 1, "to_nlsys": None}


def __getattr__(name):
    if name in _WHERE:
        where = _WHERE[name]
        module, attr = where if isinstance(where, tuple) else (where, name)
        value = getattr(importlib.import_module(f".{module}", __name__), attr)
        if name in _CASE_NUMBERS:
            cases = importlib.import_module(".analysis.studies.cases", __name__)
            value = cases.with_case_numbers(value, _CASE_NUMBERS[name])
        globals()[name] = value          # found once: later lookups do not come here
        return value
    raise AttributeError(f"module 'quadadrc' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
