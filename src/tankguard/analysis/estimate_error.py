"""How far the robot's own external-torque estimate strays from the truth along a recorded run.

A threshold detector alarms on the estimate, so what it must let through is the estimate's
error (model, sensors' offsets and noise, unseen friction) on top of every planned contact. The
sim's contact truth (sim/ground_truth: contacts on the robot's bodies, the held peg's included,
and sim-applied wrenches) gives the error tick by tick, matched on seq. Forces compare the
estimate's O_F_ext_hat_K force with the true force on the hand, both in the base frame: equal
when only the hand is touched, as in a nominal run.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from tankguard.analysis.errors import AnalysisError
from tankguard.protocol.codec import typename_of
from tankguard.protocol.json_record import JsonRecord
from tankguard.protocol.messages import RobotState, SimGroundTruth
from tankguard.recording.columns import read_tables

__all__ = ["EstimateError", "NoTruthError", "estimate_error"]


class NoTruthError(AnalysisError):
    """A recording without the sim's contact truth (a real robot's, or a run without it)."""


@dataclass(frozen=True)
class EstimateError(JsonRecord):
    """The estimate minus the truth over a run's ticks: per joint [N m], at the hand [N].

    tau_hat_max is what the estimate itself reached, planned contact included: the least a
    threshold must be to let the run through.
    """

    ticks: int
    tau_error_p95: tuple[float, ...]
    tau_error_max: tuple[float, ...]
    force_error_p95: float
    force_error_max: float
    tau_hat_max: tuple[float, ...]
    force_hat_max: float


def _rounded(values: npt.NDArray[np.float64]) -> tuple[float, ...]:
    return tuple(round(float(v), 3) for v in values)


def estimate_error(path: str | os.PathLike[str]) -> EstimateError:
    """The estimate's error along the run recorded at path; NoTruthError without the truth."""
    tables = read_tables(path, (RobotState, SimGroundTruth)).tables
    states = tables[RobotState].records
    truth = tables[SimGroundTruth].records
    # Both have fixed layouts.
    assert states is not None
    assert truth is not None
    if not len(truth):
        raise NoTruthError(
            f"{path} holds no {typename_of(SimGroundTruth)}: record the run with the sim's "
            "contact truth (a robot-server on the sim, or a batch run with truth)"
        )
    seq, at_state, at_truth = np.intersect1d(states["seq"], truth["seq"], return_indices=True)
    if not len(seq):
        raise NoTruthError(f"{path}: no state has its tick's truth (no common seq)")
    tau_hat = states["tau_ext_hat_filtered"][at_state]
    tau_error = np.abs(tau_hat - truth["tau_ext"][at_truth])
    force_hat = states["o_f_ext_hat_k"][at_state, :3]
    force_error = np.linalg.norm(force_hat - truth["f_ext_tcp"][at_truth], axis=1)
    return EstimateError(
        ticks=len(seq),
        tau_error_p95=_rounded(np.percentile(tau_error, 95, axis=0)),
        tau_error_max=_rounded(tau_error.max(axis=0)),
        force_error_p95=round(float(np.percentile(force_error, 95)), 3),
        force_error_max=round(float(force_error.max()), 3),
        tau_hat_max=_rounded(np.abs(tau_hat).max(axis=0)),
        force_hat_max=round(float(np.linalg.norm(force_hat, axis=1).max()), 3),
    )
