"""Robust tuning with exact gradients through CVODES (analysis/robust_tuning.py)."""

from __future__ import annotations

import numpy as np
import pytest

from quadadrc.analysis.robust_tuning import RobustProblem, grid_search, robust_tune


@pytest.fixture(scope="module")
def problem():
    return RobustProblem.build(loads=(0.0, 6.0), release=True, t_final=4.0)


@pytest.mark.slow
def test_gradient_matches_central_differences(problem):
    th = problem.default + np.array([0.1, -0.2])
    J, g = problem.cost_and_gradient(th)
    h = 1e-4
    fd = [(float(problem.J(th + h * e)) - float(problem.J(th - h * e))) / (2 * h)
          for e in np.eye(2)]
    np.testing.assert_allclose(g, fd, rtol=2e-3)
    assert J == pytest.approx(float(problem.J(th)))


def test_constraint_is_sufficient_for_the_phase_margin(problem):
    """Where the soft circle condition holds, python-control's margin of every load's loop
    is at least the target."""
    import control

    from quadadrc.analysis.ladrc_sympy import fast_tf
    for w0, wc in [(20.0, 2.0), (40.0, 3.0), (60.0, 3.3), (10.0, 1.0)]:
        th = np.log([w0, wc])
        if float(np.min(np.asarray(problem.C(th)))) >= 0:
            for _, b, a in problem.plants:
                pm = control.stability_margins(fast_tf("L", w0, wc, problem.b0, b, a))[1]
                assert pm >= problem.pm_target


@pytest.mark.slow
def test_gradient_optimum_is_feasible_and_beats_the_grid_of_the_same_budget(problem):
    r = robust_tune(problem)
    opt = r["optimum"]
    assert opt.feasible and opt.min_phase_margin_deg >= problem.pm_target
    g = grid_search(problem, opt.evaluations)
    assert g.evaluations <= opt.evaluations
    assert opt.itae <= g.itae


def test_no_load_and_no_release_is_refused_naming_the_loads():
    from quadadrc.validation import InputError
    with pytest.raises(InputError, match=r"loads = \(\) and no release leave no scenario"):
        RobustProblem.build(loads=(), release=False)
