# The paper's case studies as plain data: references, vehicle changes and duration.

from __future__ import annotations

from dataclasses import dataclass

from ..model.params import LoadRelease, VehicleParams
from .references import ReferenceSet

__all__ = ["CaseStudy", "CASES", "get_case"]


@dataclass(frozen=True)
class CaseStudy:
    number: int
    title: str
    reference: ReferenceSet
    t_final: float                  # s
    controllers: tuple[str, ...]    # the paper's comparison set
    release: LoadRelease = LoadRelease()

    def vehicle(self, base: VehicleParams) -> VehicleParams:
        return base.with_overrides(release=self.release)


CASES = {
    1: CaseStudy(1, "Case Study 1: steps z_d = 6 m, phi_d = 45 deg, theta_d = 35 deg, "
                    "psi_d = 55 deg from rest, 5 kg vehicle + 3 kg load",
                 ReferenceSet.case1(), 10.0, ("ladrc",)),
}


def get_case(number) -> CaseStudy:
    try:
        return CASES[int(number)]
    except (KeyError, ValueError, TypeError):
        raise ValueError(f"case = {number!r} is not known; allowed: "
                         + ", ".join(str(k) for k in CASES)) from None
