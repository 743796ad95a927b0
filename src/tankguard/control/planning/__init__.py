"""The task-based optimisation of the thesis's Sec. III-A, with CasADi (no zenoh).

- symbolic_dynamics: the arm's RNEA, M(q) and kinematics as CasADi expressions.
- symbolic_spring: the spring of eqs. (4)-(6) in CasADi (the numpy one is control.spatial_spring).
- bspline: the stiffness curves' uniform B-spline basis (eq. 17).
- problem: PlanningProblem, the closed-loop model's data; peg_in_hole and double_pendulum
  build one.
- closed_loop: one step of the arm under the time-varying Cartesian impedance.
- optimiser: optimise(problem) -> control.plan.Plan, its costs (eqs. 20-25, 4.1).
"""

__all__: list[str] = []
