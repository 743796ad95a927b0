"""The panda profile's estimate at rest is in its stated band; the default profile's is not."""

from __future__ import annotations

import numpy as np
import pytest

from tankguard.sim_robot.config import DEFAULT_PROFILE, PANDA_PROFILE
from tankguard.workflows.model_error import REST_POSES, rest_wrench

# The band PANDA_PROFILE is calibrated to (its docstring, the README): real arms report about
# 2 N and 0.5 N m at rest, pose dependent.
FORCE_BAND_N = (0.5, 5.0)
MEAN_FORCE_BAND_N = (1.0, 3.0)
TORQUE_MAX_NM = 1.5


@pytest.mark.parametrize("seed", [0, 1])
def test_the_panda_estimate_at_rest_is_in_its_band(seed: int) -> None:
    rest = [rest_wrench(PANDA_PROFILE, pose, seed=seed) for pose in REST_POSES]
    forces = [r.force_norm for r in rest]
    assert all(FORCE_BAND_N[0] <= f <= FORCE_BAND_N[1] for f in forces), forces
    assert MEAN_FORCE_BAND_N[0] <= np.mean(forces) <= MEAN_FORCE_BAND_N[1], forces
    assert max(r.torque_norm for r in rest) <= TORQUE_MAX_NM
    assert len({r.force for r in rest}) == len(rest)  # pose dependent


def test_the_default_estimate_at_rest_is_the_noise_alone() -> None:
    rest = rest_wrench(DEFAULT_PROFILE, "ready")
    assert rest.force_norm < 0.1
    assert rest.torque_norm < 0.05
