"""The paper's reproduction and the toolkit's studies around it: the paper's case studies
and the entry points that take their numbers (``cases``: ``quadadrc.simulate(1, ...)``),
campaigns of many scenarios of a case (``campaign``), the linear analysis at hover
(``hover_linear``), the checks of the tuning, Lyapunov and limit-cycle tools
(``tool_checks``), the integrators against CVODES (``integrators``), the claims of the paper
graded on the runs (``claims``), a case's controllers side by side (``comparison``), the
adaptive-rate search the paper leaves out (``rate_search``), the paper's model against the
rigid body (``rigid_body``) and the disturbances beyond the paper (``disturbances``).

They stand on the generic tools of :mod:`quadadrc.analysis` (linearisation, Lyapunov
sampling, stability maps) and return dataclasses; the CLI and the report both call them and
the report's sections only render (the layer order: a generic analysis never imports a
study, ``tests/test_layers.py``).
"""


def steps(progress, items, desc: str, total: int | None = None):
    """``items`` passed through ``progress`` (tqdm's signature: ``progress(items, desc=...,
    total=...)``), True for tqdm's own bar, or as they are when it is None or False: how a
    study reports its groups of work (its ``progress`` argument) and prints nothing by
    default. ``total``: the count of an iterator (a list's is its length).

    >>> list(steps(None, [1, 2], "runs"))
    [1, 2]
    >>> list(steps(lambda it, desc, total: (print(desc, total), it)[1], "ab", "maps"))
    maps 2
    ['a', 'b']
    """
    if total is None:
        items = list(items)
        total = len(items)
    if not progress:
        return items
    if progress is True:
        from tqdm import tqdm
        return tqdm(items, desc=desc, total=total)
    return progress(items, desc=desc, total=total)
