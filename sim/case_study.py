"""What a run is asked to do, as plain data: a :class:`CaseStudy` (the references, the
horizon, the load's release, the held noise and the start), and the two stages the
toolkit's own tools stand on when no case is given: :data:`STEPS` (the analyses' loop of a
controller named without a case) and :data:`HOVER` (the disturbance, tuning and limit-cycle
tools' level hover).

The paper's case studies (1, 2, 3) and their numbers live with its reproduction,
``quadadrc.analysis.studies.cases``: the simulation layer takes case objects, never names
(``quadadrc.simulate(1, ...)`` resolves the number there).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..model.params import LoadRelease
from .disturbances import WhiteNoise
from .references import ReferenceSet, Step

__all__ = ["CaseStudy", "STEPS", "HOVER"]


@dataclass(frozen=True, repr=False)
class CaseStudy:
    """A case: what :func:`quadadrc.sim.api.prepare` runs a controller on.

    Examples
    --------
    >>> from quadadrc.sim.references import ReferenceSet, Step
    >>> climb = CaseStudy("climb", "a 2 m climb from rest", ReferenceSet(
    ...     z=Step(2.0), phi=Step(0.0), theta=Step(0.0), psi=Step(0.0)), 5.0)
    >>> climb
    <CaseStudy 'climb': a 2 m climb from rest; 5 s>
    """

    number: int | str               # its label: the paper's 1, 2, 3, or a name
    title: str
    reference: ReferenceSet
    t_final: float                  # s
    controllers: tuple[str, ...] = ()   # the comparison set (the paper's, for its cases)
    release: LoadRelease = LoadRelease()
    noise: WhiteNoise | None = None
    x0_plant: tuple | None = None   # the rigid body's initial state (None: at rest at 0)
    at_equilibrium: bool = False    # start at the closed loop's equilibrium (hover)

    def __repr__(self) -> str:
        extra = "".join([f"; load release {self.release.kind}" if self.release.kind != "none"
                         else "", "; held noise" if self.noise is not None else "",
                         "; from equilibrium" if self.at_equilibrium else ""])
        return f"<CaseStudy {self.number!r}: {self.title}; {self.t_final:g} s{extra}>"

    @property
    def label(self) -> str:
        """How messages name it: "Case 1", "the hover case"."""
        return f"Case {self.number}" if isinstance(self.number, int) else \
            f"the {self.number} case"


STEPS = CaseStudy("steps", "steps z_d = 6 m, phi_d = 45 deg, theta_d = 35 deg, psi_d = 55 deg "
                           "from rest, 10 s (the references of the paper's Cases 1-3)",
                  ReferenceSet.case1(), 10.0)

HOVER = CaseStudy("hover", "Hover: level hover held at 6 m, from the closed loop's "
                           "equilibrium there, 20 s: the plain stage on which each "
                           "disturbance is seen alone",
                  ReferenceSet(z=Step(6.0, initial=6.0), phi=Step(0.0), theta=Step(0.0),
                               psi=Step(0.0)), 20.0, ("bp-aladrc", "ladrc", "dsadrc"),
                  x0_plant=(0.0, 0.0, 6.0) + (0.0,) * 9, at_equilibrium=True)
