"""ISO/TS 15066 Annex A's body model: effective mass, contact stiffness and force limits per region.

Facts both sides need: the sim builds a body part from a region's mass and stiffness, analysis
judges a contact force against the region's limit. Values from Tables A.2 and A.3: m_H is the
effective mass [kg], stiffness K [N/m], the permissible quasi-static (a clamped, constrained
contact) and transient (a free, unconstrained one) forces [N]. The transient limit of skull and
face is "not permitted": None.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Final

__all__ = [
    "BODY_PART_RGBA",
    "BODY_PART_TOUCHED_RGBA",
    "BODY_REGIONS",
    "BodyRegion",
    "RegionModel",
    "region_model",
]

BODY_PART_RGBA: Final = (0.95, 0.75, 0.6, 1.0)
"""A body part's colour wherever it is drawn: the sim's pad, the live view, the video."""
BODY_PART_TOUCHED_RGBA: Final = (0.9, 0.1, 0.1, 1.0)
"""Its colour while something touches it (the live view, the video)."""


class BodyRegion(StrEnum):
    """The body regions of ISO/TS 15066 Annex A (the names of scenario files)."""

    SKULL = "skull"
    FACE = "face"
    NECK = "neck"
    BACK = "back"
    CHEST = "chest"
    ABDOMEN = "abdomen"
    PELVIS = "pelvis"
    UPPER_ARM = "upper_arm"
    LOWER_ARM = "lower_arm"
    HAND = "hand"
    THIGH = "thigh"
    LOWER_LEG = "lower_leg"


@dataclass(frozen=True, slots=True)
class RegionModel:
    """One region: effective mass [kg], stiffness [N/m], force limits [N] (None: not permitted)."""

    region: BodyRegion
    mass: float
    stiffness: float
    quasi_static_force: float
    transient_force: float | None

    def force_limit(self, *, constrained: bool) -> float:
        """The permissible force [N]: quasi-static for a clamped contact, else transient (a
        region where transient contact is not permitted gets its quasi-static limit)."""
        if constrained or self.transient_force is None:
            return self.quasi_static_force
        return self.transient_force


_N_PER_MM: Final = 1000.0

BODY_REGIONS: Final[dict[BodyRegion, RegionModel]] = {
    model.region: model
    for model in (
        RegionModel(BodyRegion.SKULL, 4.4, 150 * _N_PER_MM, 130.0, None),
        RegionModel(BodyRegion.FACE, 4.4, 75 * _N_PER_MM, 65.0, None),
        RegionModel(BodyRegion.NECK, 1.2, 50 * _N_PER_MM, 150.0, 300.0),
        RegionModel(BodyRegion.BACK, 40.0, 35 * _N_PER_MM, 210.0, 420.0),
        RegionModel(BodyRegion.CHEST, 40.0, 25 * _N_PER_MM, 140.0, 280.0),
        RegionModel(BodyRegion.ABDOMEN, 40.0, 10 * _N_PER_MM, 110.0, 220.0),
        RegionModel(BodyRegion.PELVIS, 40.0, 25 * _N_PER_MM, 180.0, 360.0),
        RegionModel(BodyRegion.UPPER_ARM, 3.0, 30 * _N_PER_MM, 150.0, 300.0),
        RegionModel(BodyRegion.LOWER_ARM, 2.0, 40 * _N_PER_MM, 160.0, 320.0),
        RegionModel(BodyRegion.HAND, 0.6, 75 * _N_PER_MM, 140.0, 280.0),
        RegionModel(BodyRegion.THIGH, 75.0, 50 * _N_PER_MM, 220.0, 440.0),
        RegionModel(BodyRegion.LOWER_LEG, 75.0, 60 * _N_PER_MM, 130.0, 260.0),
    )
}


def region_model(name: str) -> RegionModel:
    """The model of a region by name; ValueError naming the valid ones."""
    try:
        return BODY_REGIONS[BodyRegion(name)]
    except ValueError:
        valid = ", ".join(r.value for r in BodyRegion)
        raise ValueError(f"unknown body region {name!r}; valid: {valid}") from None
