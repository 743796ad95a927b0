"""How one physical Panda's links differ from the shipped model: drawn once per robot.

The shipped URDF is Gaz et al.'s identified set (RA-L 2019), which reproduces Franka's own model
to 0.03 % and the measured torques of their arm to ~1.4 %. Per-link values of an identified model
are not unique (only its base parameters are), so the error of one arm is drawn per link:
log-normal mass and inertia scales, a Gaussian shift of the centre of mass. Only the plant gets
them; the robot's model of itself and the controller's stay on the URDF, as a real arm's do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from tankguard.sim_robot.mujoco_bindings import MjSpec

__all__ = ["PERTURBED_BODIES", "BodyError", "apply_inertial_errors", "draw_inertial_errors"]

PERTURBED_BODIES: Final = (*(f"panda_link{i}" for i in range(1, 8)), "panda_hand")
"""The arm's moving links and the hand; the fingers' 15 g are left as they are."""
_INERTIA_STREAM: Final = 1  # the robot seed's stream for its links (2: sim_robot.sensor_offsets)


@dataclass(frozen=True, slots=True)
class BodyError:
    """One body's true inertial parameters relative to the model's.

    Attributes:
        mass_scale: true / model mass [-].
        com_shift: true minus model centre of mass, in the body's frame [m].
        inertia_scale: true / model inertia about the centre of mass, every axis alike (a
            uniform scale keeps the tensor physical, which MuJoCo checks) [-].
    """

    mass_scale: float
    com_shift: tuple[float, float, float]
    inertia_scale: float


def draw_inertial_errors(
    robot_seed: int, mass_error: float, com_error: float, inertia_error: float
) -> dict[str, BodyError]:
    """Every perturbed body's error: scales exp(sigma x N(0, 1)) for the relative sigmas
    mass_error and inertia_error, a N(0, com_error^2 I) shift [m]; the same robot_seed, the
    same robot."""
    rng = np.random.default_rng([robot_seed, _INERTIA_STREAM])
    draws = rng.standard_normal((len(PERTURBED_BODIES), 5))
    return {
        name: BodyError(
            mass_scale=float(np.exp(mass_error * row[0])),
            com_shift=(
                float(com_error * row[1]),
                float(com_error * row[2]),
                float(com_error * row[3]),
            ),
            inertia_scale=float(np.exp(inertia_error * row[4])),
        )
        for name, row in zip(PERTURBED_BODIES, draws, strict=True)
    }


def apply_inertial_errors(spec: MjSpec, errors: dict[str, BodyError]) -> None:
    """Give spec's bodies their true inertials (the URDF's are full tensors: fullinertia)."""
    for name, error in errors.items():
        body = spec.body(name)
        body.mass = float(body.mass) * error.mass_scale
        body.ipos = [float(x) + dx for x, dx in zip(body.ipos, error.com_shift, strict=True)]
        body.fullinertia = [float(x) * error.inertia_scale for x in body.fullinertia]
