"""Pre-impact safety: ISO/TS 15066's transient limits for the points of interest, and a plan's
margins against them.

A free (transient) contact of a robot part of effective mass m_R with a body region (effective
mass m_H, stiffness K, permissible transient force F) is within the limit while the energy it
transfers, 1/2 mu v_rel^2 with the reduced mass mu = (1/m_H + 1/m_R)^-1, stays under the
region's F^2 / (2K) (Annex A, eqs. A.5-A.6): equivalently while v_rel <= F / sqrt(mu K). The
body part is taken at rest, so v_rel is the POI's own speed, and m_R is the POI's reflected
mass along its motion (control.points_of_interest). Where Annex A does not permit a transient
contact at all (skull, face) its quasi-static force is the bound, as elsewhere in the project
(protocol.body_regions.RegionModel.force_limit).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np

from tankguard.control.errors import ControlError
from tankguard.control.points_of_interest import PoiMotion
from tankguard.protocol.body_regions import RegionModel
from tankguard.protocol.json_record import JsonRecord
from tankguard.protocol.validation import number, string, table

__all__ = [
    "ENERGY_SLACK",
    "PhaseRegions",
    "PoiMargin",
    "PreImpactError",
    "check_margins",
    "energy_limit",
    "margins_from_json",
    "pre_impact_margins",
    "reduced_mass",
    "speed_limit",
    "transferred_energy",
    "transient_force",
]

# A margin may be broken by this much of its energy limit and still pass: what the optimiser's
# constraint allows (control.planning.optimiser) plus its tolerance.
ENERGY_SLACK: Final = 0.02


def transient_force(region: RegionModel) -> float:
    """The force [N] a free contact with region may reach."""
    return region.force_limit(constrained=False)


def reduced_mass(human_mass: float, robot_mass: float) -> float:
    """mu = (1/m_H + 1/m_R)^-1 [kg]."""
    return human_mass * robot_mass / (human_mass + robot_mass)


def energy_limit(region: RegionModel) -> float:
    """The energy [J] a free contact may transfer to region: F^2 / (2 K)."""
    return transient_force(region) ** 2 / (2.0 * region.stiffness)


def speed_limit(region: RegionModel, robot_mass: float) -> float:
    """The relative speed [m/s] at which a part of robot_mass [kg] meets region's limit:
    F / sqrt(mu K)."""
    return transient_force(region) / math.sqrt(
        reduced_mass(region.mass, robot_mass) * region.stiffness
    )


def transferred_energy(region: RegionModel, robot_mass: float, speed: float) -> float:
    """1/2 mu v^2 [J]: what a part of robot_mass meeting region at speed would transfer."""
    return 0.5 * reduced_mass(region.mass, robot_mass) * speed * speed


@dataclass(frozen=True, slots=True)
class PhaseRegions:
    """A phase, its rows [start, end] of a trajectory, and the regions it may meet."""

    phase: str
    start: int
    end: int
    regions: tuple[RegionModel, ...]


@dataclass(frozen=True)
class PoiMargin(JsonRecord):
    """One POI in one phase, at the moment and against the region where it comes closest to
    its limit: its speed [m/s] and reflected mass [kg] there, the speed limit at that mass, the
    energy it would transfer and its limit [J], the time [s]; and the phase's duration [s]."""

    phase: str
    poi: str
    region: str
    speed: float
    speed_limit: float
    reflected_mass: float
    energy_j: float
    energy_limit_j: float
    t_s: float
    phase_duration_s: float

    @property
    def ratio(self) -> float:
        """The energy against its limit (<= 1: within it)."""
        return self.energy_j / self.energy_limit_j

    @property
    def duration_needed_s(self) -> float:
        """The phase's duration at which the same path, slowed uniformly, meets the limit: the
        speeds scale with 1 / duration and the reflected masses do not change."""
        return self.phase_duration_s * max(1.0, self.speed / self.speed_limit)

    @classmethod
    def from_json(cls, data: Mapping[str, object]) -> PoiMargin:
        """A margin a plan file holds; ValidationError naming the key that is wrong."""
        numbers = (
            "speed",
            "speed_limit",
            "reflected_mass",
            "energy_j",
            "energy_limit_j",
            "t_s",
            "phase_duration_s",
        )
        values = {key: number(key, data.get(key)) for key in numbers}
        return cls(
            phase=string("phase", data.get("phase")),
            poi=string("poi", data.get("poi")),
            region=string("region", data.get("region")),
            **values,
        )


class PreImpactError(ControlError):
    """A plan breaks a pre-impact limit. margin: the worst one."""

    def __init__(self, margin: PoiMargin, problem: str) -> None:
        self.margin = margin
        super().__init__(
            f"no plan for {problem} within ISO/TS 15066's transient limits: in phase "
            f"{margin.phase!r} the {margin.poi} would meet the {margin.region} at "
            f"{margin.speed:.3f} m/s (reflected mass {margin.reflected_mass:.2f} kg, "
            f"{margin.energy_j:.3f} J of {margin.energy_limit_j:.3f} J); it needs at most "
            f"{margin.speed_limit:.3f} m/s, a phase of about {margin.duration_needed_s:.1f} s "
            f"instead of {margin.phase_duration_s:.1f} s"
        )


def pre_impact_margins(
    motion: PoiMotion, phases: Sequence[PhaseRegions], dt: float
) -> tuple[PoiMargin, ...]:
    """Per phase that names regions and per POI present in it, the margin where it is least."""
    margins = []
    for phase in phases:
        if not phase.regions:
            continue
        rows = slice(phase.start, phase.end + 1)
        for i, poi in enumerate(motion.names):
            speed = motion.speed[rows, i]
            mass = motion.mass[rows, i]
            moving = motion.present[rows, i] & np.isfinite(mass)
            if not moving.any():
                continue
            closest: list[tuple[float, int, RegionModel]] = []
            for region in phase.regions:
                mu = region.mass * mass / (region.mass + mass)
                ratio = np.where(moving, 0.5 * mu * speed**2, -np.inf) / energy_limit(region)
                k = int(np.argmax(ratio))
                closest.append((float(ratio[k]), k, region))
            _, k, region = max(closest, key=lambda c: c[0])
            m_r = float(mass[k])
            margins.append(
                PoiMargin(
                    phase=phase.phase,
                    poi=poi,
                    region=region.region.value,
                    speed=float(speed[k]),
                    speed_limit=speed_limit(region, m_r),
                    reflected_mass=m_r,
                    energy_j=transferred_energy(region, m_r, float(speed[k])),
                    energy_limit_j=energy_limit(region),
                    t_s=(phase.start + k) * dt,
                    phase_duration_s=(phase.end - phase.start) * dt,
                )
            )
    return tuple(margins)


def check_margins(margins: Sequence[PoiMargin], problem: str) -> None:
    """PreImpactError naming the worst margin when one is broken beyond ENERGY_SLACK."""
    if not margins:
        return
    worst = max(margins, key=lambda m: m.ratio)
    if worst.ratio > 1.0 + ENERGY_SLACK:
        raise PreImpactError(worst, problem)


def margins_from_json(value: object) -> tuple[PoiMargin, ...]:
    """The margins of a plan file's facts (a list of objects)."""
    if not isinstance(value, list | tuple):
        raise ControlError(f"pre_impact: expected a list of margins, got {value!r}")
    return tuple(PoiMargin.from_json(table("pre_impact[]", item)) for item in value)
