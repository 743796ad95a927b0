"""The emulated Franka robot: FCI torque-control semantics on a MuJoCo plant, in one process.

One ``step`` is one 1 kHz FCI tick. The command answers the current state (same seq); the
robot validates it, processes it as libfranka does (low-pass, rate limit, saturation), adds its
own gravity and friction compensation, steps the plant, reads its sensors, estimates the
external torque from those sensors and its own model, runs the threshold detector and returns
the next state.

What ``step`` does on a problem (it always advances time by exactly one tick):

- ``None`` (a lost packet): the last processed torque is held (extrapolated). The 20th loss in
  a row raises communication_constraints_violation: the motion aborts with a reflex.
- a stale command (seq is not the current state's seq): refused with StaleCommandError and
  otherwise treated as a lost packet (it counts towards the 20, the torque is held).
- a wrongly sized or non-finite tau_d: refused with CommandSizeError / NonFiniteCommandError;
  if a motion was running it is aborted into a safe stop, robot_mode IDLE (no Errors flag: the
  franka::Errors set has none for this, the refusal is the report).
- a reflex or a stop: commands (valid or not) are not applied until automatic_error_recovery().
- a joint past its limit, faster than DQ_MAX, or a tau_J beyond the sensors' range
  (sim_robot.limits): joint_position_limits_violation, joint_velocity_violation,
  tau_j_range_violation, each a reflex like a collision's. The plant's end stops are hard at the
  URDF's joint ranges, so the arm also stops there physically.

In a stop (IDLE or REFLEX) the robot's internal controller brakes with joint damping until all
joints are slower than stop_hold_velocity (or stop_brake_time has passed), then holds that pose
with a joint spring and the damping; gravity and friction are still compensated. tau_j_d is 0
while stopped.

The robot starts in MOVE (torque control running from tick 0, as the lock-step protocol has no
"start motion" request). The detector runs in every mode, so a collision while stopped turns
IDLE into REFLEX. control_command_success_rate counts the ticks since the motion started (at
most the last 100) and is 0 when no motion runs, as in libfranka. set_collision_behavior is
accepted at any time.

``step_checked`` returns StepResult(state, error) and never raises for a refused command;
``step`` raises the refusal after the tick (robot.state and error.state are the new state).

The hand is ``robot.gripper`` (SimGripper, franka::Gripper's actions); each tick advances its
running action before the physics step. With SimConfig.world the scene holds the peg-in-hole
world, and ``world_truth()`` reads its truth (evaluation only).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np

from tankguard.protocol.messages import (
    CollisionBehavior,
    Errors,
    RobotMode,
    RobotState,
    SimGroundTruth,
    SimHumanTruth,
    TorqueCommand,
)
from tankguard.protocol.robot import (
    CONTROL_PERIOD_NS,
    LOST_COMMANDS_LIMIT,
    NUM_JOINTS,
    SUCCESS_RATE_WINDOW,
    Vector,
)
from tankguard.sim_robot.collision import CollisionDetector, CollisionThresholds
from tankguard.sim_robot.config import SimConfig
from tankguard.sim_robot.errors import (
    CommandRefusedError,
    CommandSizeError,
    NonFiniteCommandError,
    NoWorldError,
    StaleCommandError,
    UnknownBodyError,
)
from tankguard.sim_robot.friction import GazFriction
from tankguard.sim_robot.gripper import SimGripper
from tankguard.sim_robot.ground_truth import GroundTruthProbe
from tankguard.sim_robot.human import HumanDriver
from tankguard.sim_robot.inertial_errors import draw_inertial_errors
from tankguard.sim_robot.internal_model import InternalModel
from tankguard.sim_robot.limits import LIMIT_ERRORS, LimitMonitor
from tankguard.sim_robot.mujoco_bindings import mujoco
from tankguard.sim_robot.mujoco_panda import (
    CONTROL_TIMESTEP,
    URDF_HAND_MASS,
    build_panda,
    command_finger_width,
    finger_width,
)
from tankguard.sim_robot.noise_block import NoiseBlock
from tankguard.sim_robot.observer import ExternalTorqueEstimator
from tankguard.sim_robot.sensor_offsets import DriftingOffsets
from tankguard.sim_robot.torque_processing import TorqueProcessor
from tankguard.sim_robot.world_truth import WorldProbe, WorldTruth

__all__ = ["SimRobot", "StepResult"]

_DT: Final = CONTROL_TIMESTEP
_NO_ERRORS: Final = Errors()


def _frozen(array: Vector) -> Vector:
    array.setflags(write=False)
    return array


_IDENTITY_16: Final = _frozen(np.eye(4).reshape(16, order="F"))
_ZEROS_7: Final = _frozen(np.zeros(NUM_JOINTS))
_DQ_END: Final = 2 * NUM_JOINTS  # the measured array: q, dq, then tau_J


def _split_measured(measured: Vector) -> tuple[Vector, Vector, Vector]:
    """q, dq and tau_J: views of a tick's measured array."""
    return measured[:NUM_JOINTS], measured[NUM_JOINTS:_DQ_END], measured[_DQ_END:]


@dataclass(frozen=True, slots=True)
class StepResult:
    """The state after one tick and the refusal of the command that tick, if any."""

    state: RobotState
    error: CommandRefusedError | None


class SimRobot:
    """The emulated Panda behind the FCI: torque control, sensors, estimator, reflexes.

    States are snapshots: each holds its own arrays, except read-only constants (f_t_ee, ee_t_k,
    dq_d, ddq_d) and the Errors objects, which are shared between states until they change;
    do not mutate a state.

    Args:
        config: the configuration; SimConfig() by default.
    """

    def __init__(self, config: SimConfig | None = None) -> None:
        self.config = config = config if config is not None else SimConfig()
        self._build_models(config)
        self._bind_views()
        self._place_at_start(config)
        self._add_hand_world_and_human(config)
        self._set_up_noise_and_friction(config)
        self._set_up_processing(config)
        self._allocate_tick_buffers()
        self._measure_first_state()

    def _build_models(self, config: SimConfig) -> None:
        """The plant (the true masses, the scene) and the robot's model of itself (the URDF's
        links, the believed hand and payload)."""
        mismatch = config.mismatch
        links = (
            draw_inertial_errors(
                mismatch.robot_seed,
                mismatch.link_mass_error,
                mismatch.link_com_error,
                mismatch.link_inertia_error,
            )
            if mismatch.perturbs_links
            else None
        )
        self._plant = build_panda(
            hand_mass=URDF_HAND_MASS + mismatch.hand_mass_error,
            payload_mass=mismatch.payload_mass,
            payload_com=mismatch.payload_com,
            table=config.table,
            floor=config.floor,
            world=config.world,
            human=config.human,
            inertial_errors=links,
        )
        self.model = InternalModel(
            hand_mass=URDF_HAND_MASS,
            payload_mass=mismatch.believed_payload_mass,
            payload_com=mismatch.payload_com,
            finger_width=config.finger_width_init,
        )
        """The robot's model of itself (libfranka's Model), with the believed masses."""

    def _bind_views(self) -> None:
        """The plant's ids, its MjData and the views of it that every tick reads and writes."""
        ids = self._plant.ids
        self._ids = ids
        self._m = self._plant.model
        self._d = self._plant.new_data()
        a, v = ids.arm_qpos, ids.arm_dof
        self._arm_q = slice(a, a + NUM_JOINTS)
        self._arm_v = slice(v, v + NUM_JOINTS)
        arm_u = slice(ids.arm_actuator, ids.arm_actuator + NUM_JOINTS)
        # MjData attribute access builds a new numpy wrapper each time: keep the views.
        self._qpos: Vector = self._d.qpos
        self._qvel: Vector = self._d.qvel
        self._q_true: Vector = self._d.qpos[self._arm_q]
        self._dq_true: Vector = self._d.qvel[self._arm_v]
        self._ctrl_arm: Vector = self._d.ctrl[arm_u]
        self._qfrc_arm: Vector = self._d.qfrc_applied[self._arm_v]
        self._damping_arm: Vector = self._m.dof_damping[self._arm_v]
        self._xfrc: Vector = self._d.xfrc_applied

    def _place_at_start(self, config: SimConfig) -> None:
        """The arm at q_init, the fingers at their initial width, the servo holding it."""
        self._q_true[:] = config.q_init
        for address in self._ids.finger_qpos:
            self._qpos[address] = config.finger_width_init / 2
        command_finger_width(self._plant, self._d, config.finger_width_init)
        mujoco.mj_forward(self._m, self._d)

    def _add_hand_world_and_human(self, config: SimConfig) -> None:
        """The Franka Hand, the world's probe and the human's driver (when there are any)."""
        self.gripper = SimGripper(self._plant, self._d)
        """The Franka Hand: homing, move, grasp, stop, state (franka::Gripper)."""
        self._world_probe = (
            WorldProbe(self._plant, self._d) if self._plant.world is not None else None
        )

        human = self._plant.human
        self._human = (
            HumanDriver(self._m, self._d, config.human, human)
            if config.human is not None and human is not None
            else None
        )
        self._human_truth: SimHumanTruth | None = None

    def _set_up_noise_and_friction(self, config: SimConfig) -> None:
        """The sensors' noise (one seeded Generator), their offsets and the Gaz friction, true
        and compensated."""
        mismatch = config.mismatch
        self._rng = np.random.default_rng(config.seed)
        self._offsets = (
            DriftingOffsets(
                mismatch.tau_j_offset,
                mismatch.tau_j_offset_time,
                mismatch.robot_seed,
                config.seed,
                _DT,
            )
            if mismatch.tau_j_offset
            else None
        )
        noise_std = np.repeat(
            [mismatch.q_noise, mismatch.dq_noise, mismatch.tau_j_noise], NUM_JOINTS
        )
        self._noise = NoiseBlock(self._rng, noise_std) if noise_std.any() else None
        # Row 0: the robot's compensation at the measured dq; row 1: the plant's friction at the
        # true dq. Both are evaluated at the end of a tick and act over the next one.
        self._friction = (
            GazFriction((mismatch.friction_compensation, mismatch.friction_scale))
            if mismatch.friction_compensation or mismatch.friction_scale
            else None
        )
        self._friction_dq = np.zeros((2, NUM_JOINTS))
        friction_rows = (
            self._friction.torque(self._friction_dq)
            if self._friction is not None
            else np.zeros((2, NUM_JOINTS))
        )
        self._compensation = friction_rows[0]  # views of the friction buffer
        self._friction_true = friction_rows[1]

    def _set_up_processing(self, config: SimConfig) -> None:
        """libfranka's torque processing, the estimator, the detector and the stop controller."""
        self._processor = TorqueProcessor(
            _DT, rate_limit=config.rate_limit, cutoff_hz=config.lowpass_cutoff_hz
        )
        self._observer = ExternalTorqueEstimator(
            config.observer_gain, _DT, config.observer_cutoff_hz
        )
        self._detector = CollisionDetector(config.collision_thresholds())
        self._limits = LimitMonitor()
        self._probe = GroundTruthProbe(self._plant, self._d)
        self._lambda_eye = np.eye(6) * config.wrench_damping**2
        self._normal = np.zeros((6, 6))
        self._stop_stiffness = np.array(config.stop_stiffness)
        self._stop_damping = np.array(config.stop_damping)

    def _allocate_tick_buffers(self) -> None:
        """The per-tick buffers, the motion's start and the end effector's constants."""
        self._tau_link = np.zeros(NUM_JOINTS)
        self._tau_cmd = np.zeros(NUM_JOINTS)
        self._hold_q = np.zeros(NUM_JOINTS)
        self._pose = np.zeros((4, 4), order="F")
        self._pose[3, 3] = 1.0
        self._pose_flat = self._pose.reshape(16, order="F")  # a view: F-contiguous
        self._pose_rotation = self._pose[:3, :3]
        self._pose_position = self._pose[:3, 3]
        self._wrench_rhs = np.zeros(6)

        self._last_motion_errors = _NO_ERRORS
        self._brake_until = 0
        self._start_motion()
        self._wrench_bodies: dict[int, None] = {}
        self._m_ee = self.model.hand_mass
        self._m_load = self.model.payload_mass
        self._f_t_ee = _frozen(self.model.flange_t_tcp.reshape(16, order="F").copy())

    def _measure_first_state(self) -> None:
        """The state before the first tick: measured, estimated, the observer started."""
        self._seq = 0
        # Before the first tick the robot was holding itself at its true pose: the link felt
        # the gravity of the robot's model there.
        self._tau_link[:] = self.model.gravity_torque(self._q_true)
        measured = self._measure()
        q, dq, tau_j = _split_measured(measured)
        self.model.update(q, dq)
        self._observer.start(self.model.mass, self.model.bias, dq)
        self._q_meas = q
        self._dq_meas = dq
        self._tau_j = tau_j
        self._update_friction()
        self._state = self._make_state(measured, np.zeros(NUM_JOINTS), self._observer.filtered)

    # ------------------------------------------------------------------ properties

    @property
    def state(self) -> RobotState:
        """The current tick's state; the next command must carry its seq."""
        return self._state

    @property
    def mode(self) -> RobotMode:
        """The current robot_mode."""
        return self._mode

    @property
    def collision_behavior(self) -> CollisionBehavior:
        """The thresholds in force, as the protocol's message."""
        return self._detector.thresholds.to_message()

    @property
    def finger_width(self) -> float:
        """The fingers' width, joint1 + joint2 [m] (the gripper's own reading)."""
        return finger_width(self._plant, self._d)

    @property
    def plant_fingers(self) -> tuple[float, float]:
        """Sim only: the two finger joint positions [m]."""
        first, second = self._ids.finger_qpos
        return float(self._qpos[first]), float(self._qpos[second])

    @property
    def plant_q(self) -> Vector:
        """Sim only: the plant's true joint positions [rad] (a copy)."""
        return self._q_true.copy()

    @property
    def plant_dq(self) -> Vector:
        """Sim only: the plant's true joint velocities [rad/s] (a copy)."""
        return self._dq_true.copy()

    # ------------------------------------------------------------------ requests

    def set_collision_behavior(self, behavior: CollisionBehavior | CollisionThresholds) -> None:
        """libfranka's setCollisionBehavior (4-argument form), in force from the next tick.

        Raises CollisionBehaviorError on thresholds that are mis-sized, non-finite, negative or
        lower > upper; the thresholds in force are then unchanged.
        """
        if isinstance(behavior, CollisionThresholds):
            thresholds = CollisionThresholds.create(
                behavior.lower_torque,
                behavior.upper_torque,
                behavior.lower_force,
                behavior.upper_force,
            )
        else:
            thresholds = CollisionThresholds.from_message(behavior)
        self._detector.thresholds = thresholds

    def _start_motion(self) -> None:
        """Torque control from scratch: no errors, no stop, an empty success-rate window."""
        self._mode = RobotMode.MOVE
        self._errors = _NO_ERRORS
        self._braking = False
        self._holding = False
        self._lost_in_row = 0
        self._window = [0] * SUCCESS_RATE_WINDOW
        self._window_pos = 0
        self._window_count = 0
        self._window_size = 0

    def automatic_error_recovery(self) -> None:
        """Clear errors and latched collisions, leave the stop and resume torque control (MOVE).

        last_motion_errors keeps the errors of the aborted motion. The current state is
        replaced by a copy (same seq) showing the recovered mode and flags.
        """
        self._detector.clear()
        self._limits.recovered(self._q_meas)
        self._processor.reset()
        self._damping_arm[:] = 0.0
        self._start_motion()
        self._state = dataclasses.replace(
            self._state,
            robot_mode=int(RobotMode.MOVE),
            current_errors=_NO_ERRORS,
            joint_collision=np.zeros(NUM_JOINTS),
            cartesian_collision=np.zeros(6),
            tau_j_d=np.zeros(NUM_JOINTS),
            control_command_success_rate=0.0,
        )

    def begin_motion(self) -> None:
        """A new controller's motion (a new lease): from MOVE or a safe stop (IDLE), torque
        control starts afresh, as a libfranka program's control() does; a reflex stays until
        automatic_error_recovery()."""
        if self._mode is not RobotMode.REFLEX:
            self.automatic_error_recovery()

    def end_motion(self, *, lost: bool) -> None:
        """The controller is gone (its lease ended) while a motion may run.

        lost: it vanished (killed, disconnected): the motion aborts with
        communication_constraints_violation, as FCI's does when the commands stop; otherwise it
        released the robot: a safe stop (IDLE). Either way the robot brakes and holds from the
        next tick; the current state is replaced by a copy (same seq) that shows it.
        """
        if self._mode is not RobotMode.MOVE:
            return
        if lost:
            self._raise_errors(communication_constraints_violation=True)
        else:
            self._enter_stop(RobotMode.IDLE)
        self._state = dataclasses.replace(
            self._state,
            robot_mode=int(self._mode),
            current_errors=self._errors,
            last_motion_errors=self._last_motion_errors,
            tau_j_d=np.zeros(NUM_JOINTS),
        )

    def set_finger_width(self, width: float) -> None:
        """Sim only: set the hand's position servo to a width in [0, 0.08] [m] at once.

        Bypasses the gripper's actions (gripper.hold_width): a running one ends unreported.
        """
        self.gripper.hold_width(width)

    def apply_external_wrench(self, body: str, wrench: Sequence[float] | Vector) -> None:
        """Sim only, not FCI: a wrench [fx fy fz tx ty tz] ([N], [N m], base frame) that acts
        on a robot body's centre of mass from the next tick until changed or cleared.
        """
        bodies = self._ids.bodies
        if body not in bodies:
            raise UnknownBodyError(f"unknown robot body {body!r}; valid: {', '.join(bodies)}")
        array = np.array(wrench, dtype=np.float64)
        if array.shape != (6,) or not np.isfinite(array).all():
            raise ValueError(f"wrench must be 6 finite numbers, got {wrench!r}")
        index = bodies[body]
        self._xfrc[index] = array
        if array.any():
            self._wrench_bodies[index] = None
        else:
            self._wrench_bodies.pop(index, None)

    def clear_external_wrenches(self) -> None:
        """Sim only: remove every wrench set by apply_external_wrench."""
        self._xfrc[:] = 0.0
        self._wrench_bodies.clear()

    def ground_truth(self) -> SimGroundTruth:
        """Sim only: the true external torques and contacts of the current tick.

        tau_ext sums J_c^T f_c over contacts touching robot bodies and the sim-applied wrenches
        (no joint-limit or equality forces); f_ext_tcp is the force on hand, fingers and
        payload; n_contacts counts contacts only.
        """
        truth = self._probe.measure(tuple(self._wrench_bodies))
        return SimGroundTruth(
            seq=self._seq,
            time=self._seq * CONTROL_PERIOD_NS,
            tau_ext=truth.tau_ext,
            f_ext_tcp=truth.f_ext_hand,
            n_contacts=truth.n_contacts,
        )

    def world_truth(self) -> WorldTruth:
        """Sim only: the peg-in-hole world's truth at the current tick (evaluation only).

        Raises NoWorldError when the robot was built without SimConfig.world.
        """
        if self._world_probe is None:
            raise NoWorldError("this robot has no peg-in-hole world: SimConfig.world is None")
        return self._world_probe.measure(self._seq)

    def human_truth(self) -> SimHumanTruth | None:
        """Sim only: the human body part's truth at the current tick (None without a human or
        before the first tick)."""
        return self._human_truth

    # ------------------------------------------------------------------ the tick

    def step(self, command: TorqueCommand | None) -> RobotState:
        """Advance one tick (see the module docstring); raises a refusal after the tick."""
        result = self.step_checked(command)
        if result.error is not None:
            raise result.error
        return result.state

    def step_checked(self, command: TorqueCommand | None) -> StepResult:
        """Advance one tick; a refused command is returned as the error, never raised."""
        error: CommandRefusedError | None = None
        arrived = False
        if command is not None:
            error = self._check(command)
            arrived = error is None
        moving = self._mode is RobotMode.MOVE
        if error is not None and moving and not isinstance(error, StaleCommandError):
            self._enter_stop(RobotMode.IDLE)
            moving = False
        if moving:
            if arrived:
                self._processor.process(self._tau_cmd)
                self._lost_in_row = 0
            else:
                self._lost_in_row += 1
            self._record(arrived)
            if self._lost_in_row >= LOST_COMMANDS_LIMIT:
                self._raise_errors(communication_constraints_violation=True)
                moving = False

        model = self.model
        ctrl = self._ctrl_arm
        np.add(model.gravity, self._compensation, out=ctrl)
        if moving:
            ctrl += self._processor.last
        else:
            self._stop_torque(ctrl)
        tau_link = np.subtract(ctrl, self._friction_true, out=self._tau_link)
        self.gripper.advance()
        if self._human is not None:
            self._human.before_step(self._seq)
        mujoco.mj_step(self._m, self._d)
        if not moving:
            # The brake's damping is integrated implicitly: it acted with the new velocity.
            tau_link -= self._damping_arm * self._dq_true

        self._seq += 1
        if self._human is not None:
            self._human_truth = self._human.after_step(self._seq)
        measured = self._measure()
        q, dq, tau_j = _split_measured(measured)
        dtau_j = (tau_j - self._tau_j) * (1.0 / _DT)
        model.update(q, dq)
        tau_ext = self._observer.update(tau_j, dq, model.mass, model.bias)
        self._q_meas = q
        self._dq_meas = dq
        self._tau_j = tau_j
        self._update_friction()
        state = self._make_state(measured, dtau_j, tau_ext)
        self._state = state
        if error is not None:
            error.state = state
        return StepResult(state, error)

    # ------------------------------------------------------------------ internals

    def _check(self, command: TorqueCommand) -> CommandRefusedError | None:
        seq = command.seq
        if seq != self._seq:
            return StaleCommandError(
                seq, f"command answers seq {seq}, the current state is seq {self._seq}"
            )
        try:
            tau = np.asarray(command.tau_d, dtype=np.float64)
        except (TypeError, ValueError):
            return CommandSizeError(seq, f"tau_d must be {NUM_JOINTS} numbers [N m]")
        if tau.shape != (NUM_JOINTS,):
            return CommandSizeError(
                seq, f"tau_d must have {NUM_JOINTS} entries [N m], got shape {tau.shape}"
            )
        # One dot product spots NaN/inf in the common case; the exact test only confirms.
        if not math.isfinite(np.dot(tau, tau)) and not np.isfinite(tau).all():
            return NonFiniteCommandError(seq, f"tau_d must be finite [N m], got {tau.tolist()}")
        self._tau_cmd[:] = tau
        return None

    def _update_friction(self) -> None:
        """Friction compensation and physical friction for the next tick (row buffers)."""
        if self._friction is None:
            return
        rows = self._friction_dq
        rows[0] = self._dq_meas
        rows[1] = self._dq_true
        self._friction.torque(rows)
        np.negative(self._friction_true, out=self._qfrc_arm)

    def _record(self, arrived: bool) -> None:
        slot = self._window_pos
        self._window_count += arrived - self._window[slot]
        self._window[slot] = arrived
        self._window_pos = (slot + 1) % SUCCESS_RATE_WINDOW
        if self._window_size < SUCCESS_RATE_WINDOW:
            self._window_size += 1

    def _enter_stop(self, mode: RobotMode) -> None:
        self._mode = mode
        self._processor.reset()
        self._damping_arm[:] = self._stop_damping
        self._braking = True
        self._brake_until = self._seq + round(self.config.stop_brake_time / _DT)
        self._holding = False
        self._lost_in_row = 0

    def _raise_errors(self, **flags: bool) -> None:
        errors = dataclasses.replace(self._errors, **flags)
        self._errors = errors
        self._last_motion_errors = errors
        if self._mode is not RobotMode.REFLEX:
            self._enter_stop(RobotMode.REFLEX)

    def _stop_torque(self, tau: Vector) -> None:
        """Add the stop controller's spring to tau; its damping lives in the plant."""
        if self._braking and (
            self._seq >= self._brake_until
            or bool((np.abs(self._dq_meas) < self.config.stop_hold_velocity).all())
        ):
            self._braking = False
            self._holding = True
            self._hold_q[:] = self._q_meas
        if self._holding:
            tau += self._stop_stiffness * (self._hold_q - self._q_meas)

    def _measure(self) -> Vector:
        """This tick's measured q, dq and tau_J in one new read-only array of 21 (the state's
        arrays are views of it, shared by the fields that repeat them)."""
        n = NUM_JOINTS
        measured = np.empty(3 * n)
        measured[:n] = self._q_true
        measured[n:_DQ_END] = self._dq_true
        measured[_DQ_END:] = self._tau_link
        if self._noise is not None:
            measured += self._noise.row()
        if self._offsets is not None:
            measured[_DQ_END:] += self._offsets.advance()
        return _frozen(measured)

    def _make_state(self, measured: Vector, dtau_j: Vector, tau_ext: Vector) -> RobotState:
        """The state from the measurements (q, dq and tau_J side by side) and the estimate;
        runs the detector and the limit checks (sim_robot.limits), whose new violations end
        in the same reflex."""
        q, dq, tau_j = _split_measured(measured)
        model = self.model
        # O_F_ext_hat_K by damped least squares of J^T F = tau_ext, with a 6x6 Cholesky solve.
        jacobian = model.jacobian
        normal = np.matmul(jacobian, jacobian.T, out=self._normal)
        normal += self._lambda_eye
        np.matmul(jacobian, tau_ext, out=self._wrench_rhs)
        mujoco.mju_cholFactor(normal, 0.0)
        o_f = np.empty(6)
        mujoco.mju_cholSolve(o_f, normal, self._wrench_rhs)
        rotation = model.tcp_rotation_flat.reshape(3, 3)
        k_f = (o_f.reshape(2, 3) @ rotation).reshape(6)
        joint_contact, cartesian_contact, new_joint, new_cartesian = self._detector.update(
            tau_ext, o_f
        )
        if new_joint or new_cartesian:
            self._raise_errors(
                joint_reflex=self._errors.joint_reflex or new_joint,
                cartesian_reflex=self._errors.cartesian_reflex or new_cartesian,
            )
        violated = self._limits.check(measured)
        if any(violated):
            new = {name: True for name, hit in zip(LIMIT_ERRORS, violated, strict=True) if hit}
            if any(not getattr(self._errors, name) for name in new):
                self._raise_errors(**new)
        self._pose_rotation[:] = rotation
        self._pose_position[:] = model.tcp_position
        o_t_ee = _frozen(self._pose_flat.copy())  # shared with o_t_ee_d, as q with q_d and theta
        moving = self._mode is RobotMode.MOVE
        # libfranka reports 0 when no control loop runs.
        rate = self._window_count / self._window_size if moving and self._window_size else 0.0
        return RobotState(
            seq=self._seq,
            time=self._seq * CONTROL_PERIOD_NS,
            o_t_ee=o_t_ee,
            o_t_ee_d=o_t_ee,
            f_t_ee=self._f_t_ee,
            ee_t_k=_IDENTITY_16,
            m_ee=self._m_ee,
            m_load=self._m_load,
            m_total=self._m_ee + self._m_load,
            q=q,
            q_d=q,
            dq=dq,
            dq_d=_ZEROS_7,
            ddq_d=_ZEROS_7,
            theta=q,
            dtheta=dq,
            tau_j=tau_j,
            tau_j_d=self._processor.last.copy() if moving else np.zeros(NUM_JOINTS),
            dtau_j=dtau_j,
            tau_ext_hat_filtered=tau_ext.copy(),
            o_f_ext_hat_k=o_f,
            k_f_ext_hat_k=k_f,
            joint_contact=joint_contact,
            joint_collision=self._detector.joint_collision.copy(),
            cartesian_contact=cartesian_contact,
            cartesian_collision=self._detector.cartesian_collision.copy(),
            current_errors=self._errors,
            last_motion_errors=self._last_motion_errors,
            control_command_success_rate=rate,
            robot_mode=int(self._mode),
        )
