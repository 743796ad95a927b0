"""Iterative learning of the plan's feed-forward from completed runs (the adaption law the
thesis's reference has and the thesis left out).

The plan's torque is open loop; the task-free joint impedance tau_TF = K_TF (q* - q) +
B_TF (dq* - dq) corrects what the plant does differently from the planner's model, and what it
had to push in one run it will have to push again in the next, at the same task time: the
mismatch is repeatable (the robot's model errors, friction, the payload), the noise is not.
So after each completed run the feed-forward learns a share of that feedback (feedback-error
learning, a PD-type iterative learning control law whose PD is the controller's own K_TF and
B_TF, so that the learning needs no model of the plant beyond the controller's gains):

    u_{k+1}(t) = Q[ u_k(t) + gain * tau_TF,k(t + lead) ],   tau_TB,k+1 = tau_TB,0 + u_{k+1}

- gain in (0, 1]: how much of the last run's feedback moves into the feed-forward. With 1 the
  feed-forward takes all of it at once, which overshoots where the plant's answer lags; half of
  it is the usual start.
- lead [s]: the feedback of a moment later is what the torque now would have prevented (the
  plant's answer lags its torque); a lead of the order of the closed loop's lag keeps the
  learning's high frequencies in phase.
- Q, a zero-phase low-pass filter with its -3 dB point at cutoff_hz: what the plant cannot
  follow, or what is noise, is not learned, so that it cannot build up over the iterations
  (the robustness filter of ILC: it trades the last bit of tracking for stability where the
  plant's answer is uncertain, above the cutoff). A Gaussian kernel: its gain falls
  monotonically from 1 and never exceeds it at any frequency, so Q itself can amplify
  nothing, and it has no phase; the ends are mirrored.

Only the learned part u is filtered, never the optimiser's own torque (its phase switches and
its gripper's steps stay as planned). The learned plan keeps the optimiser's q*, dq* and
stiffness: it is the same motion, pushed by a better feed-forward.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from tankguard.control.energy_budget import plan_content_hash
from tankguard.control.errors import ControlError
from tankguard.control.plan import Plan, PlanLineage
from tankguard.protocol.robot import Vector
from tankguard.protocol.validation import number, reraised

__all__ = ["LearningConfigError", "LearningLaw", "learned_plan", "q_filter"]

_KERNEL_SIGMAS: Final = 4.0  # the kernel's half-width in standard deviations


class LearningConfigError(ControlError, ValueError):
    """The learning law's settings are out of their range; the message names which."""


@dataclass(frozen=True)
class LearningLaw:
    """The learning law's settings (the module docstring): gain [-], cutoff_hz [Hz], lead_s [s]."""

    gain: float = 0.5
    cutoff_hz: float = 2.0
    lead_s: float = 0.02

    def __post_init__(self) -> None:
        with reraised(LearningConfigError.from_validation):
            number("learning.gain", self.gain, minimum=1e-3, maximum=1.0)
            number("learning.cutoff_hz", self.cutoff_hz, minimum=0.05, maximum=20.0)
            number("learning.lead_s", self.lead_s, minimum=0.0, maximum=0.5)

    def to_json(self) -> dict[str, float]:
        """The settings, as a learned plan's lineage names them."""
        return {"gain": self.gain, "cutoff_hz": self.cutoff_hz, "lead_s": self.lead_s}


def q_filter(signal: Vector, dt_s: float, cutoff_hz: float) -> Vector:
    """signal (samples x joints, every dt_s) low-passed at cutoff_hz without phase lag.

    A Gaussian of standard deviation sigma has the gain exp(-2 pi^2 sigma^2 f^2): 1/sqrt(2)
    at f = cutoff_hz for sigma = sqrt(ln 2) / (2 pi cutoff_hz).
    """
    nyquist = 0.5 / dt_s
    if not cutoff_hz < nyquist:
        raise LearningConfigError(
            f"learning.cutoff_hz {cutoff_hz} must be below the plan grid's Nyquist frequency "
            f"{nyquist:g} Hz"
        )
    sigma = np.sqrt(np.log(2.0)) / (2.0 * np.pi * cutoff_hz) / dt_s  # [samples]
    half = max(1, int(np.ceil(_KERNEL_SIGMAS * sigma)))
    offsets = np.arange(-half, half + 1)
    kernel = np.exp(-0.5 * (offsets / sigma) ** 2)
    kernel /= kernel.sum()
    width = min(half, signal.shape[0] - 1)
    padded = np.pad(signal, ((width, width), (0, 0)), mode="reflect")
    if width < half:  # a signal shorter than the kernel: its ends held beyond the mirror
        padded = np.pad(padded, ((half - width, half - width), (0, 0)), mode="edge")
    filtered: Vector = np.stack(
        [np.convolve(padded[:, j], kernel, mode="valid") for j in range(signal.shape[1])], axis=1
    )
    return filtered


def _led(feedback: Vector, steps: int) -> Vector:
    """feedback(t + steps dt): shifted earlier, its last sample held at the end."""
    if steps == 0:
        return feedback
    return np.vstack((feedback[steps:], np.repeat(feedback[-1:], steps, axis=0)))


def learned_plan(plan: Plan, feedback: Vector, law: LearningLaw, runs: tuple[str, ...]) -> Plan:
    """The next iteration's plan: plan's feed-forward plus what law learns from feedback, the
    mean task-free torque tau_TF of the completed runs (named by runs) on plan's grid
    (analysis.learning_runs)."""
    if feedback.shape != plan.tau_tb.shape or not np.all(np.isfinite(feedback)):
        raise ControlError(
            f"the runs' feedback must be finite of the plan's shape {plan.tau_tb.shape}, got "
            f"{feedback.shape}"
        )
    learned = np.zeros_like(plan.tau_tb) if plan.learned is None else plan.learned
    steps = round(law.lead_s / plan.dt_s)
    update = q_filter(learned + law.gain * _led(feedback, steps), plan.dt_s, law.cutoff_hz)
    iteration = 1 if plan.lineage is None else plan.lineage.iteration + 1
    return Plan(
        task_hash=plan.task_hash,
        dt_s=plan.dt_s,
        q=plan.q,
        dq=plan.dq,
        tau_tb=plan.tau_tb - learned + update,
        tau_gravity=plan.tau_gravity,
        stiffness=plan.stiffness,
        gripper=plan.gripper,
        facts=plan.facts,
        learned=update,
        lineage=PlanLineage(plan_content_hash(plan), iteration, law.to_json(), runs),
    )
