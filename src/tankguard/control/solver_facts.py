"""What the optimiser found and how, as a plan file keeps it: the solver's end, the cost terms,
the phase ends' errors, the plan's peaks, the parameters it solved with, its coefficients."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import MISSING, dataclass

from tankguard.control.pre_impact import PoiMargin, margins_from_json
from tankguard.protocol.json_record import JsonRecord
from tankguard.protocol.validation import (
    ValidationError,
    integer,
    number,
    numbers,
    string,
    table,
)

__all__ = ["SolverFacts"]


def _named_numbers(key: str, value: object) -> dict[str, float]:
    return {name: number(f"{key}.{name}", v) for name, v in table(key, value).items()}


@dataclass(frozen=True)
class SolverFacts(JsonRecord):
    """problem: its name; solver, evaluation: which solver, and how the model was evaluated
    (compiled or CasADi's virtual machine); status, iterations, solve_s [s], dual_infeasibility:
    how it ended; costs: each term of the cost at the optimum, total_cost their sum;
    phase_end_errors_mm: each phase end's distance from its target [mm]; peak_stiffness
    (k_o [N m/rad], k_p, k_v [N/m]), peak_torque_rate [N m/s], peak_spring_energy_j [J]: the
    plan's peaks; parameters: the weights and bounds it solved with; alpha: the stiffness
    splines' coefficients (3 x n_coefs, row-major); pre_impact: each point of interest's least
    margin per phase that names body regions (control.pre_impact; none in an older file)."""

    problem: str
    solver: str
    evaluation: str
    status: str
    iterations: int
    solve_s: float
    costs: Mapping[str, float]
    total_cost: float
    phase_end_errors_mm: tuple[float, ...]
    peak_stiffness: Mapping[str, float]
    peak_torque_rate: float
    peak_spring_energy_j: float
    parameters: Mapping[str, object]
    alpha: tuple[float, ...]
    dual_infeasibility: float | None = None
    pre_impact: tuple[PoiMargin, ...] = ()

    @classmethod
    def from_json(cls, data: Mapping[str, object]) -> SolverFacts:
        """The facts a plan file holds; ValidationError naming the key that is wrong."""
        missing = [
            f.name for f in dataclasses.fields(cls) if f.default is MISSING and f.name not in data
        ]
        if missing:
            raise ValidationError("facts", f"the keys {missing}", sorted(data), "have every fact")
        dual = data.get("dual_infeasibility")
        return cls(
            problem=string("problem", data["problem"]),
            solver=string("solver", data["solver"]),
            evaluation=string("evaluation", data["evaluation"]),
            status=string("status", data["status"]),
            iterations=integer("iterations", data["iterations"]),
            solve_s=number("solve_s", data["solve_s"]),
            costs=_named_numbers("costs", data["costs"]),
            total_cost=number("total_cost", data["total_cost"]),
            phase_end_errors_mm=numbers("phase_end_errors_mm", data["phase_end_errors_mm"]),
            peak_stiffness=_named_numbers("peak_stiffness", data["peak_stiffness"]),
            peak_torque_rate=number("peak_torque_rate", data["peak_torque_rate"]),
            peak_spring_energy_j=number("peak_spring_energy_j", data["peak_spring_energy_j"]),
            parameters=dict(table("parameters", data["parameters"])),
            alpha=numbers("alpha", data["alpha"]),
            dual_infeasibility=None if dual is None else number("dual_infeasibility", dual),
            pre_impact=margins_from_json(data.get("pre_impact", [])),
        )
