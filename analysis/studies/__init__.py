"""The paper's reproduction and the toolkit's studies around it: the claims of the paper
graded on the runs (``claims``), a case's controllers side by side (``comparison``), the
adaptive-rate search the paper leaves out (``rate_search``), the paper's model against the
rigid body (``rigid_body``) and the disturbances beyond the paper (``disturbances``).

They stand on the generic tools of :mod:`quadadrc.analysis` (linearisation, Lyapunov
sampling, stability maps) and return dataclasses; the CLI and the report both call them and
the report's sections only render (the layer order: a generic analysis never imports a
study, ``tests/test_layers.py``).
"""
