"""The paper's case studies as plain data: references, vehicle changes and duration."""

from __future__ import annotations

from dataclasses import dataclass

from ..model.params import LoadRelease
from ..validation import InputError
from .disturbances import WhiteNoise
from .references import ReferenceSet, Step

__all__ = ["CaseStudy", "CASES", "get_case", "run_folder"]


@dataclass(frozen=True)
class CaseStudy:
    number: int | str
    title: str
    reference: ReferenceSet
    t_final: float                  # s
    controllers: tuple[str, ...]    # the paper's comparison set
    release: LoadRelease = LoadRelease()
    noise: WhiteNoise | None = None
    x0_plant: tuple | None = None   # the rigid body's initial state (None: at rest at 0)
    at_equilibrium: bool = False    # start at the closed loop's equilibrium (hover)


CASES = {
    1: CaseStudy(1, "Case Study 1: steps z_d = 6 m, phi_d = 45 deg, theta_d = 35 deg, "
                    "psi_d = 55 deg from rest, 5 kg vehicle + 3 kg load",
                 ReferenceSet.case1(), 10.0, ("bp-aladrc", "ladrc", "dsadrc")),
    2: CaseStudy(2, "Case Study 2: the Case-1 steps with Gaussian white noise (mean 0, "
                    "variance 2.5) on every channel, held over 0.01 s",
                 ReferenceSet.case1(), 10.0, ("bp-aladrc", "bp-ladrc", "ladrc"),
                 noise=WhiteNoise()),
    3: CaseStudy(3, "Case Study 3: the Case-1 steps while the 3 kg load is released down to "
                    "0.5 kg along a smooth ramp from 2 s to 8 s",
                 ReferenceSet.case1(), 12.0, ("bp-aladrc", "bp-aladrc-nomass"),
                 release=LoadRelease(kind="ramp", final_load=0.5, t_start=2.0, t_end=8.0)),
    "hover": CaseStudy("hover", "Hover: level hover held at 6 m, from the closed loop's "
                                "equilibrium there, 20 s: the plain stage on which each "
                                "disturbance is seen alone",
                       ReferenceSet(z=Step(6.0, initial=6.0), phi=Step(0.0), theta=Step(0.0),
                                    psi=Step(0.0)), 20.0, ("bp-aladrc", "ladrc", "dsadrc"),
                       x0_plant=(0.0, 0.0, 6.0) + (0.0,) * 9, at_equilibrium=True),
}


def get_case(number) -> CaseStudy:
    """The case study ``number``: 1, 2, 3 (ints: 1.0 or "1" are not case numbers) or
    "hover"."""
    if isinstance(number, bool) or not isinstance(number, (int, str)) or number not in CASES:
        raise InputError(f"case = {number!r} is not known; allowed: "
                         + ", ".join(repr(k) if isinstance(k, str) else str(k) for k in CASES))
    return CASES[number]


def run_folder(case: int | str, kinematics: str = "paper", allocation: str = "paper",
               vehicle: str | None = None) -> str:
    """Output folder of a case's runs: ``case1`` for the paper's vehicle, kinematics and
    allocation (the reproduction), ``case1_rigid-body``, ``case1_rigid-body_decoupled``,
    ``case1_vehicle-LABEL`` (a user's vehicle: the CLI's label is the file name and a hash of
    what it holds), ... otherwise, so runs on
    different physics never overwrite each other.

    Examples
    --------
    >>> run_folder(1, "rigid-body", "decoupled")
    'case1_rigid-body_decoupled'
    >>> run_folder(1, vehicle="light_quad-0123abcd")
    'case1_vehicle-light_quad-0123abcd'
    """
    base = case if isinstance(case, str) else f"case{case}"
    if vehicle is not None:
        base += f"_vehicle-{vehicle}"
    return base + "".join(f"_{v}" for v in (kinematics, allocation) if v != "paper")
