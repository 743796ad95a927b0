"""The task-based optimisation of Sec. III-A with CasADi: alpha* = argmin J_t s.t. k- <= k(t) <= k+.

Single shooting, as the thesis: the decision variables are the 3 N_coefs B-spline coefficients
of k_o, k_p, k_v (eq. 17), the closed-loop model (control.planning.closed_loop) is rolled out
over the horizon with CasADi's mapaccum, and the cost is

    J_t = J_e + J_j + J_m + J_k + J_r

- J_e = w1 sum_phases ||H_n^v(T_i) - I||_F^2 at each phase's end (eq. 20);
- J_j = w2 sum_j int |d^n q_j / dt^n| dt, n = 3 (jerk) or 2 (eq. 21 as printed);
- J_m = w3 sum_j int (C tau_j^2 + tau_j dq_j)^+ dt (eq. 4.1) or eq. (24)'s summed form;
- J_k = w4 alpha^T alpha (eq. 25), alpha in its own units (N/m, N m/rad);
- J_r = torque_rate_weight int sum_j ((|dtau_j/dt| - limit)^+)^2 dt, ours: keeps the plan's
  torque rate under the Franka's 1000 N m/s.

|.| and (.)^+ are smoothed (sqrt(x^2 + e^2)) so the gradient exists everywhere. The TCP must
end each phase within position_tolerance of its target: a constraint, so a task the arm cannot
do ends with the solver's status instead of a plan. Pre-impact safety is one more: in each phase
that names body regions, every point of interest's transferable energy 1/2 mu |v|^2 stays
within each region's F^2 / (2K) at every step (control.pre_impact), as the sum of the squared
relative excesses, at most _PRE_IMPACT_TOLERANCE^2: one constraint row (each row costs the
solver a reverse sweep of the rollout), exactly zero with a zero gradient wherever the limits
hold, so it pulls on a plan only where one would break them (IPOPT's path still moves a little
with the extra row: the shipped task's cost by 0.004 %). A plan that still breaks a limit is
refused (control.pre_impact.PreImpactError) naming the point, the phase and the speed it
would need. Bounds on the coefficients bound k(t) for all t (bspline). IPOPT with a
limited-memory Hessian; the exact gradient by reverse-mode AD.
"""

from __future__ import annotations

import atexit
import functools
import math
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Final, NamedTuple, TypeAlias

import casadi as ca
import numpy as np
import pinocchio as pin

from tankguard.control.cartesian_impedance import relative_pose
from tankguard.control.errors import ControlError
from tankguard.control.plan import Plan
from tankguard.control.planning.bspline import basis_matrix
from tankguard.control.planning.closed_loop import closed_loop_step, tcp_pose_function
from tankguard.control.planning.problem import PlanningProblem, PreImpact
from tankguard.control.planning.symbolic_dynamics import SymbolicArm
from tankguard.control.points_of_interest import HELD_WEIGHT, anchors, poi_motion
from tankguard.control.pre_impact import (
    PoiMargin,
    check_margins,
    energy_limit,
    pre_impact_margins,
)
from tankguard.control.solver_facts import SolverFacts
from tankguard.control.spatial_spring import SpatialSpring
from tankguard.control.task_parameters import MetabolicCost
from tankguard.protocol.json_record import JsonObject
from tankguard.protocol.robot import Vector

# A trajectory's quantities: CasADi symbols while the problem is built, numbers (DM) when it
# is evaluated at the optimum.
Symbolic: TypeAlias = ca.MX | ca.DM

__all__ = [
    "COST_TERMS",
    "PlanningError",
    "Progress",
    "TrajectoryCosts",
    "c_compiler",
    "objective_function",
    "optimise",
    "trajectory_costs",
    "trajectory_margins",
]

COST_TERMS: Final = ("pose_error", "smoothness", "metabolic", "stiffness", "torque_rate")
_SMOOTHING: Final = 1e-3  # e of the smoothed |x| and (x)^+, in each term's own units
# The solver meets the scaled constraints to 1e-3 (acceptable_constr_viol_tol): d^2 / tol^2
# <= 1.001, so d <= 1.0005 tol.
_CONSTRAINT_SLACK: Final = 5e-4
_SUCCESS: Final = frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level"})
# The pre-impact row: sum of ((E / E_max - 1)^+)^2 over steps, points and regions <= this^2.
_PRE_IMPACT_TOLERANCE: Final = 0.01


class PlanningError(ControlError):
    """The optimiser found no plan. status: the solver's return status."""

    def __init__(self, message: str, status: str) -> None:
        self.status = status
        super().__init__(message)


@dataclass(frozen=True, slots=True)
class Progress:
    """One solver iteration: its number, the cost, the worst phase end's distance from its
    target beyond the tolerance [m] (0 when every phase end is within it), the time since the
    solver started [s]."""

    iteration: int
    cost: float
    violation: float
    elapsed_s: float


def _abs(x: Symbolic) -> Symbolic:
    return ca.sqrt(x * x + _SMOOTHING**2) - _SMOOTHING


def _positive(x: Symbolic) -> Symbolic:
    return 0.5 * (x + ca.sqrt(x * x + _SMOOTHING**2))


@dataclass(frozen=True)
class TrajectoryCosts:
    """The cost terms of a trajectory, as symbols (MX) or numbers (DM)."""

    terms: dict[str, Symbolic]
    position_errors_sq: Symbolic


def trajectory_costs(
    problem: PlanningProblem,
    q: Symbolic,
    dq: Symbolic,
    tau: Symbolic,
    alpha: Symbolic,
    tcp: ca.Function,
) -> TrajectoryCosts:
    """J_e, J_j, J_m, J_k, J_r of a trajectory: q, dq (nq x n+1), tau (nq x n, at the steps'
    starts), alpha (3 N_coefs); the squared distance of each phase end from its target."""
    p = problem.parameters
    planning = p.planning
    dt = problem.dt
    n = problem.n_steps
    pose_error: Symbolic = ca.DM(0.0)
    distances = []
    for step, target in zip(problem.phase_end_steps, problem.targets, strict=True):
        R, pos = tcp(q[:, step])
        R_t, p_t = ca.DM(target[:3, :3]), ca.DM(target[:3, 3])
        error_R = ca.mtimes(R_t.T, R) - ca.DM.eye(3)
        error_p = ca.mtimes(R_t.T, pos - p_t)
        pose_error += ca.sumsqr(error_R) + ca.sumsqr(error_p)
        distances.append(ca.sumsqr(pos - p_t))
    derivative = (dq[:, 1:] - dq[:, :-1]) / dt
    if planning.jerk_derivative == 3:
        derivative = (derivative[:, 1:] - derivative[:, :-1]) / dt
    dq_start = dq[:, :n]
    electrical = p.c_loss * tau * tau
    mechanical = tau * dq_start
    if planning.metabolic_cost is MetabolicCost.PER_JOINT:
        metabolic = ca.sum1(ca.sum2(_positive(electrical + mechanical)))
    else:
        metabolic = ca.sum2(ca.sum1(electrical) + _positive(ca.sum1(mechanical)))
    rate = (tau[:, 1:] - tau[:, :-1]) / dt
    excess = _positive(_abs(rate) - planning.torque_rate_limit)
    terms = {
        "pose_error": p.w1 * pose_error,
        "smoothness": p.w2 * ca.sum1(ca.sum2(_abs(derivative))) * dt,
        "metabolic": p.w3 * metabolic * dt,
        "stiffness": p.w4 * ca.sumsqr(alpha),
        "torque_rate": planning.torque_rate_weight * ca.sumsqr(excess) * dt,
    }
    return TrajectoryCosts(terms, ca.vertcat(*distances))


def c_compiler() -> str | None:
    """The C compiler CasADi's JIT can use here, if any."""
    return next((c for c in ("gcc", "cc", "clang") if shutil.which(c)), None)


@functools.cache
def _jit_directory() -> str:
    """One directory a process for the JIT's sources and libraries, removed at its exit (the
    derivatives are compiled lazily, so it must outlive each solve)."""
    directory = tempfile.mkdtemp(prefix="tankguard-jit-")
    atexit.register(shutil.rmtree, directory, ignore_errors=True)
    return directory


def _compiled(function: ca.Function, compiler: str | None) -> tuple[ca.Function, str]:
    """The function compiled to machine code when a C compiler is here (the step's rollout and
    its adjoint run ~30x faster than in CasADi's virtual machine); else itself."""
    if compiler is None:
        return function, "casadi virtual machine (no C compiler found)"
    options: JsonObject = {
        "jit": True,
        "compiler": "shell",
        # Its sources go to a directory of ours, not to the working directory.
        "jit_options": {
            "compiler": compiler,
            "flags": ["-O1"],
            "verbose": False,
            "directory": f"{_jit_directory()}/",
            # The directory goes at exit; CasADi's own clean-up of a function still alive then
            # would find its files gone and warn on stderr.
            "cleanup": False,
        },
    }
    inputs = function.sx_in()
    compiled = ca.Function(
        function.name(),
        inputs,
        function.call(inputs),
        function.name_in(),
        function.name_out(),
        options,
    )
    return compiled, f"compiled with {compiler} -O1"


class _Rollout:
    """The closed-loop rollout over the horizon as one CasADi function of the coefficients."""

    def __init__(self, problem: PlanningProblem, *, compiler: str | None) -> None:
        self.problem = problem
        parameters = problem.parameters
        self.n_coefs = parameters.n_coefs
        n = problem.n_steps
        self.step, self.evaluation = _compiled(closed_loop_step(problem), compiler)
        self.tcp = tcp_pose_function(problem)
        self.basis = basis_matrix(
            np.arange(n + 1, dtype=np.float64) * problem.dt, self.n_coefs, problem.duration
        )
        self.data = problem.step_parameters().T  # (19 + nq) x (n + 1)
        self.roll = self.step.mapaccum("rollout", n)
        self.upper = np.repeat(np.array(problem.bounds.upper), self.n_coefs)
        self.lower = np.repeat(np.array(problem.bounds.lower), self.n_coefs)
        self.poi: _PoiTerms | None = None
        if problem.pre_impact is not None and problem.pre_impact.constrained:
            function, held = _poi_function(problem, problem.pre_impact)
            self.poi = _PoiTerms(_compiled(function, compiler)[0], held)

    def alpha(self, z: Symbolic) -> Symbolic:
        """The coefficients from the variables z = log(alpha) (k_o's, k_p's, k_v's): the pose
        errors scale with 1/k, so on a log scale the cost is far better conditioned."""
        return ca.exp(z)

    def stiffness(self, alpha: Symbolic) -> Symbolic:
        """k(t) at every step, 3 x (n + 1)."""
        return ca.mtimes(ca.reshape(alpha, self.n_coefs, 3).T, ca.DM(self.basis.T))

    def trajectory(self, z: Symbolic) -> tuple[Symbolic, Symbolic, Symbolic, Symbolic]:
        """(alpha, stiffness, states 2nq x (n + 1), tau_c nq x n)."""
        problem = self.problem
        n = problem.n_steps
        alpha = self.alpha(z)
        stiffness = self.stiffness(alpha)
        x0 = ca.DM(np.concatenate((problem.q0, np.zeros(problem.bare.nq))))
        states, tau = self.roll(x0, stiffness[:, :n], ca.DM(self.data[:, :n]))
        return alpha, stiffness, ca.horzcat(x0, states), tau


class _PoiTerms(NamedTuple):
    """The points of interest's function (_poi_function) and which of them are held."""

    function: ca.Function
    held: Vector


def _poi_function(problem: PlanningProblem, pre_impact: PreImpact) -> tuple[ca.Function, Vector]:
    """poi(x, weight) -> (s, a): per point of interest |v|^2 and v^T J M^-1 J^T v (so that its
    reflected mass along its motion is s / a), M with the payload blended in by weight; and
    which of the points are held."""
    arm = SymbolicArm(problem.bare, problem.tcp_frame, problem.loaded)
    nq = arm.nq
    x = ca.SX.sym("x", 2 * nq)
    weight = ca.SX.sym("weight")
    q, dq = x[:nq], x[nq:]
    mass = arm.mass(q, weight=weight)
    speeds_sq, pulls = [], []
    resolved = anchors(problem.bare, pre_impact.pois)
    for anchor in resolved:
        _, jacobian = arm.point_kinematics(q, anchor.joint, anchor.point)
        v = ca.mtimes(jacobian, dq)
        speeds_sq.append(ca.sumsqr(v))
        pulls.append(ca.mtimes(jacobian.T, v))
    pull = ca.horzcat(*pulls)
    inverse = ca.sum1(pull * ca.solve(mass, pull)).T
    outputs = [ca.vertcat(*speeds_sq), inverse]
    function = ca.Function("poi", [x, weight], outputs, ["x", "w"], ["s", "a"])
    return function, np.array([a.held for a in resolved])


def _pre_impact_excess(problem: PlanningProblem, poi: _PoiTerms, states: Symbolic) -> Symbolic:
    """The pre-impact row (see the module's docstring), in units of its tolerance's square."""
    excess: Symbolic = ca.DM(0.0)
    for phase in problem.phase_regions():
        if not phase.regions:
            continue
        steps = list(range(phase.start, phase.end + 1))
        speed_sq, inverse = poi.function.map(len(steps))(
            states[:, steps], ca.DM(problem.payload[steps]).T
        )
        present = np.logical_not(poi.held)[:, None] | (
            problem.payload[steps][None, :] >= HELD_WEIGHT
        )
        for region in phase.regions:
            energy = 0.5 * speed_sq**2 / (inverse + speed_sq / region.mass + 1e-12)
            over = ca.fmax(energy / energy_limit(region) - 1.0, 0.0) * ca.DM(present.astype(float))
            excess += ca.sumsqr(over)
    return excess / _PRE_IMPACT_TOLERANCE**2


class _ProgressCallback(ca.Callback):
    """IPOPT's per-iteration hook: reports the iteration, the cost and the violation."""

    def __init__(
        self,
        nx: int,
        ng: int,
        phase_ends: int,
        tolerance: float,
        report: Callable[[Progress], None],
    ) -> None:
        """ng: the constraint rows, of which the first phase_ends are the phase ends'."""
        ca.Callback.__init__(self)
        self._nx, self._ng, self._phase_ends = nx, ng, phase_ends
        self._tolerance = tolerance
        self._report = report
        self.iterations = 0
        self._started = time.perf_counter()
        self.construct("progress", {})

    def get_n_in(self) -> int:
        return int(ca.nlpsol_n_out())

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return str(ca.nlpsol_out(i))

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self._nx)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self._ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg: Sequence[ca.DM]) -> list[int]:
        scaled = np.array(arg[ca.nlpsol_out().index("g")]).ravel()[: self._phase_ends]
        worst = float(np.sqrt(max(scaled.max(), 0.0))) * self._tolerance
        self._report(
            Progress(
                self.iterations,
                float(arg[ca.nlpsol_out().index("f")]),
                max(0.0, worst - self._tolerance),
                time.perf_counter() - self._started,
            )
        )
        self.iterations += 1
        return [0]


def _gravity_of_arm(model: pin.Model, q: Vector) -> Vector:
    data = model.createData()
    return np.array([pin.computeGeneralizedGravity(model, data, qi) for qi in q])


def _objective_and_constraints(rollout: _Rollout, z: ca.MX) -> tuple[Symbolic, Symbolic]:
    """J_t and the constraint rows, each <= 1: the phase ends' squared distances in units of the
    tolerance's square, then the pre-impact row when a phase names regions."""
    problem = rollout.problem
    nq = problem.bare.nq
    alpha, _, states, tau = rollout.trajectory(z)
    costs = trajectory_costs(problem, states[:nq, :], states[nq:, :], tau, alpha, rollout.tcp)
    tolerance = problem.parameters.planning.position_tolerance
    rows = [costs.position_errors_sq / tolerance**2]
    if rollout.poi is not None:
        rows.append(_pre_impact_excess(problem, rollout.poi, states))
    return ca.sum1(ca.vertcat(*costs.terms.values())), ca.vertcat(*rows)


def objective_function(problem: PlanningProblem, *, compiler: str | None = "auto") -> ca.Function:
    """J_t(z) and its gradient, as the solver sees them: z = log(alpha), 3 N_coefs values
    (k_o's coefficients, then k_p's, then k_v's)."""
    rollout = _Rollout(problem, compiler=c_compiler() if compiler == "auto" else compiler)
    z = ca.MX.sym("z", 3 * rollout.n_coefs)
    objective, _ = _objective_and_constraints(rollout, z)
    return ca.Function(
        "objective", [z], [objective, ca.gradient(objective, z)], ["z"], ["cost", "gradient"]
    )


def optimise(
    problem: PlanningProblem,
    progress: Callable[[Progress], None] | None = None,
    *,
    compiler: str | None = "auto",
) -> Plan:
    """Solve the problem; the plan, or PlanningError with the solver's status.

    compiler: the C compiler for CasADi's JIT ("auto": the first found; None: none).
    """
    started = time.perf_counter()
    rollout = _Rollout(problem, compiler=c_compiler() if compiler == "auto" else compiler)
    planning = problem.parameters.planning
    n_vars = 3 * rollout.n_coefs
    z = ca.MX.sym("z", n_vars)
    objective, g = _objective_and_constraints(rollout, z)
    callback = _ProgressCallback(
        n_vars,
        g.numel(),
        len(problem.phase_end_steps),
        planning.position_tolerance,
        progress or (lambda _: None),
    )
    solver = ca.nlpsol(
        "task_based",
        "ipopt",
        {"x": z, "f": objective, "g": g},
        {
            "iteration_callback": callback,
            "print_time": False,
            "ipopt": {
                "print_level": 0,
                "sb": "yes",
                "hessian_approximation": "limited-memory",
                "limited_memory_max_history": 30,
                "max_iter": planning.max_iterations,
                # On the Panda the limited-memory Hessian leaves IPOPT's dual infeasibility
                # large long after the cost has settled: stop once the cost has changed by
                # less than 1e-4 (relative) in each of 10 iterations at a point that meets
                # the constraints. The final dual infeasibility goes into the plan's facts.
                "tol": 1e-6,
                "acceptable_tol": 1e20,
                "acceptable_dual_inf_tol": 1e20,
                "acceptable_obj_change_tol": 1e-4,
                "acceptable_constr_viol_tol": 1e-3,
                "acceptable_iter": 10,
            },
        },
    )
    lower, upper = np.log(rollout.lower), np.log(rollout.upper)
    z0 = np.log(np.repeat(np.array(problem.initial_stiffness), rollout.n_coefs))
    result = solver(x0=np.clip(z0, lower, upper), lbx=lower, ubx=upper, lbg=0.0, ubg=1.0)
    stats = solver.stats()
    status = str(stats["return_status"])
    solve_s = time.perf_counter() - started
    z_opt = np.array(result["x"]).ravel()
    phase_rows = np.array(result["g"]).ravel()[: len(problem.phase_end_steps)]
    distances = np.sqrt(np.maximum(phase_rows, 0.0)) * planning.position_tolerance
    worst = float(distances.max())
    # The optimum's rollout, evaluated once: the margins and the plan are both made of it.
    optimum = tuple(ca.evalf(v) for v in rollout.trajectory(ca.DM(z_opt)))
    margins = _margins(problem, np.array(optimum[2]))
    check_margins(margins, problem.name)
    if status not in _SUCCESS or worst > planning.position_tolerance * (1 + _CONSTRAINT_SLACK):
        raise PlanningError(
            f"no plan for {problem.name}: the solver ended with {status} after "
            f"{stats['iter_count']} iterations; the worst phase end is {worst * 1e3:.2f} mm from "
            f"its target (tolerance {planning.position_tolerance * 1e3:.2f} mm)",
            status,
        )
    iterations, dual = int(stats["iter_count"]), float(stats["iterations"]["inf_du"][-1])
    end = (status, iterations, dual)
    return _plan(problem, rollout, optimum, end, solve_s, (distances, margins))


def _margins(problem: PlanningProblem, states: Vector) -> tuple[PoiMargin, ...]:
    """The pre-impact margins of the rollout's states (2 nq x (n + 1))."""
    if problem.pre_impact is None or not problem.pre_impact.constrained:
        return ()
    nq = problem.bare.nq
    return trajectory_margins(problem, states[:nq].T, states[nq:].T)


def trajectory_margins(problem: PlanningProblem, q: Vector, dq: Vector) -> tuple[PoiMargin, ...]:
    """A trajectory's pre-impact margins against the problem's phases' regions, q and dq (n+1,
    nq) on its grid: from pinocchio, not the optimiser's own model (none without pre_impact)."""
    if problem.pre_impact is None:
        return ()
    pois = problem.pre_impact.pois
    motion = poi_motion(problem.bare, problem.loaded, pois, q, dq, problem.payload)
    return pre_impact_margins(motion, problem.phase_regions(), problem.dt)


def _plan(
    problem: PlanningProblem,
    rollout: _Rollout,
    optimum: tuple[ca.DM, ...],
    end: tuple[str, int, float],
    solve_s: float,
    checks: tuple[Vector, tuple[PoiMargin, ...]],
) -> Plan:
    """The plan and its facts from the optimum's rollout (eq. 19: alpha, stiffness, states,
    tau_c, as _Rollout.trajectory gives them); end: the solver's status,
    iterations and final dual infeasibility; checks: the phase ends' distances [m] and the
    pre-impact margins."""
    status, iterations, dual = end
    distances, margins = checks
    nq = problem.bare.nq
    alpha, stiffness, states, tau = optimum
    states_np = np.array(states)
    _, tau_last = rollout.step(states[:, -1], stiffness[:, -1], rollout.data[:, -1])
    tau_tb = np.hstack((np.array(tau), np.array(tau_last))).T
    costs = trajectory_costs(problem, states[:nq, :], states[nq:, :], tau, alpha, rollout.tcp).terms
    cost_values = {name: float(value) for name, value in costs.items()}
    q = states_np[:nq].T
    dq = states_np[nq:].T
    rate = np.abs(np.diff(tau_tb, axis=0)) / problem.dt
    facts = SolverFacts(
        problem=problem.name,
        solver="ipopt (limited-memory Hessian)",
        evaluation=rollout.evaluation,
        status=status,
        iterations=iterations,
        solve_s=solve_s,
        costs=cost_values,
        total_cost=math.fsum(cost_values.values()),
        phase_end_errors_mm=tuple(float(d * 1e3) for d in distances),
        peak_stiffness=dict(
            zip(("k_o", "k_p", "k_v"), np.array(stiffness).max(1).tolist(), strict=True)
        ),
        peak_torque_rate=float(rate.max()),
        peak_spring_energy_j=_peak_spring_energy(problem, rollout, q, np.array(stiffness).T),
        parameters=_parameters(problem),
        alpha=tuple(np.array(alpha).ravel().tolist()),
        dual_infeasibility=dual,
        pre_impact=margins,
    )
    return Plan(
        task_hash=problem.task_hash,
        dt_s=problem.dt,
        q=q,
        dq=dq,
        tau_tb=tau_tb,
        tau_gravity=_gravity_of_arm(problem.bare, q),
        stiffness=np.array(stiffness).T,
        gripper=problem.gripper,
        facts=facts,
    )


def _peak_spring_energy(
    problem: PlanningProblem, rollout: _Rollout, q: Vector, stiffness: Vector
) -> float:
    """The Cartesian spring's largest potential energy along the plan [J] (its interaction
    energy, which J_k's low stiffness keeps down)."""
    rotations_dm, positions_dm = rollout.tcp.map(q.shape[0])(q.T)
    rotations, positions = np.array(rotations_dm), np.array(positions_dm)
    peak = 0.0
    for k in range(q.shape[0]):
        T_world_n = np.eye(4)
        T_world_n[:3, :3] = rotations[:, 3 * k : 3 * k + 3]
        T_world_n[:3, 3] = positions[:, k]
        T_world_v = np.eye(4)
        T_world_v[:3, :3] = problem.frame_rotation[k]
        T_world_v[:3, 3] = problem.frame_position[k]
        k_o, k_p, k_v = stiffness[k]
        spring = SpatialSpring(k_o * np.eye(3), np.diag([k_p, k_p, k_v]))
        peak = max(peak, spring.potential(relative_pose(T_world_v, T_world_n)))
    return peak


def _parameters(problem: PlanningProblem) -> JsonObject:
    p = problem.parameters
    planning = p.planning
    return {
        "w1": p.w1,
        "w2": p.w2,
        "w3": p.w3,
        "w4": p.w4,
        "n_coefs": p.n_coefs,
        "c_loss": p.c_loss,
        "dt": problem.dt,
        "k_lower": list(problem.bounds.lower),
        "k_upper": list(problem.bounds.upper),
        "jerk_derivative": planning.jerk_derivative,
        "metabolic_cost": planning.metabolic_cost.value,
        "position_tolerance": planning.position_tolerance,
        "torque_rate_limit": planning.torque_rate_limit,
        "damping_mass": list(problem.damping_mass),
    }
