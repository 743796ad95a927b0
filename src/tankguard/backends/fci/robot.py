"""A real Panda through pylibfranka behind the robot-server's backend seam.

The robot keeps the time (RobotClock): step writes the torque answering the current state and
blocks in libfranka's readOnce until the robot's next one. Torque control starts with the
controller's first command, as a libfranka program starts its control loop; until then, and
after the robot ended a motion (a reflex) or refused a command, states are read without
control until automatic_error_recovery re-arms it. Commands are the torques without gravity
and friction, as libfranka takes them. The robot-server imports this module only for the fci
backend: the rest of the project runs without pylibfranka.
"""

from __future__ import annotations

import sys

import numpy as np
import pylibfranka

from tankguard.backends.errors import FciError
from tankguard.backends.fci.config import SERVICE, FciConfig, RealtimeConfig
from tankguard.backends.fci.hand import FciHand, open_hand
from tankguard.backends.fci.state import robot_state_from_franka
from tankguard.backends.seam import Refusal
from tankguard.protocol.messages import CollisionBehavior, RobotState, TorqueCommand
from tankguard.protocol.robot import LOST_COMMANDS_LIMIT, NUM_JOINTS
from tankguard.sim_robot.collision import CollisionThresholds

__all__ = ["FciBackend", "open_fci"]

_REALTIME = {
    RealtimeConfig.ENFORCE: pylibfranka.RealtimeConfig.kEnforce,
    RealtimeConfig.IGNORE: pylibfranka.RealtimeConfig.kIgnore,
}
FRANKA_ERRORS = (
    pylibfranka.NetworkException,
    pylibfranka.RealtimeException,
    pylibfranka.CommandException,
    pylibfranka.ControlException,
    pylibfranka.InvalidOperationException,
    pylibfranka.FrankaException,
)


def _named(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def _refusal(command: TorqueCommand) -> Refusal | None:
    """Why a command must never reach the robot (libfranka would abort on it), or None."""
    tau = command.tau_d
    if tau.shape != (NUM_JOINTS,):
        return Refusal("CommandSizeError", f"tau_d must have {NUM_JOINTS} entries, got {tau.size}")
    if not np.isfinite(tau).all():
        return Refusal("NonFiniteCommandError", f"tau_d must be finite, got {tau.tolist()}")
    return None


class FciBackend:
    """pylibfranka's Robot as a RobotBackend and a RobotClock; its hand when it has one."""

    def __init__(
        self,
        robot: pylibfranka.Robot,
        config: FciConfig,
        hand: FciHand | None,
        first: pylibfranka.RobotState,
    ) -> None:
        self._robot = robot
        self._hand = hand
        self._deadline_ns = config.command_deadline_ns
        self._control: pylibfranka.ActiveControlBase | None = None
        self._armed = True  # the next command starts torque control
        self._tau = np.zeros(NUM_JOINTS)
        self._lost_in_row = 0
        self._seq = 0
        self._state = robot_state_from_franka(first, 0)

    @property
    def hand(self) -> FciHand | None:
        """The Franka Hand, when connected."""
        return self._hand

    @property
    def state(self) -> RobotState:
        """The current tick."""
        return self._state

    @property
    def command_deadline_ns(self) -> int:
        """How long after a state its command may arrive [ns]."""
        return self._deadline_ns

    def step(self, command: TorqueCommand | None) -> tuple[RobotState, Refusal | None]:
        """Write the command (None: hold the last torque), then wait for the next state."""
        refusal = _refusal(command) if command is not None else None
        if command is not None and refusal is None:
            self._tau = np.array(command.tau_d, dtype=np.float64)
            if self._control is None and self._armed:
                self._start_torque_control()
        if refusal is not None and self._control is not None:
            self._armed = False
            self.finish()
        self._count_lost(command is not None)
        try:
            raw = self._write_and_read() if self._control is not None else self._robot.read_once()
        except pylibfranka.NetworkException as exc:  # no state came: the robot is gone
            raise FciError(f"the robot's connection was lost: {exc}") from exc
        self._seq += 1
        self._state = robot_state_from_franka(raw, self._seq)
        return self._state, refusal

    def _start_torque_control(self) -> None:
        """Torque control from the next tick; a robot that refuses it (in a reflex from an
        earlier client, say) holds, disarmed until automatic_error_recovery."""
        try:
            self._control = self._robot.start_torque_control()
            self._control.readOnce()  # libfranka reads before the first write
        except pylibfranka.CommandException as exc:
            self._control, self._armed = None, False
            print(
                f"{SERVICE}: the robot refused torque control: {exc} (it holds; recover it "
                "with automatic_error_recovery)",
                file=sys.stderr,
                flush=True,
            )

    def _count_lost(self, arrived: bool) -> None:
        """The bridge writes the robot a torque every tick, so the robot never sees our lost
        commands: the bridge keeps FCI's rule itself and ends the motion after 20 in a row
        (the robot holds; automatic_error_recovery re-arms)."""
        if arrived or self._control is None:
            self._lost_in_row = 0
            return
        self._lost_in_row += 1
        if self._lost_in_row >= LOST_COMMANDS_LIMIT:
            print(
                f"{SERVICE}: {LOST_COMMANDS_LIMIT} commands lost in a row: ending the motion",
                file=sys.stderr,
                flush=True,
            )
            self.end_motion(lost=True)

    def begin_motion(self) -> None:
        """A new lease holder: its first command starts torque control, unless the last motion
        ended lost or in a reflex (then automatic_error_recovery must re-arm first)."""

    def end_motion(self, *, lost: bool) -> None:
        """The lease ended: finish the motion (the robot holds); a lost controller also
        disarms torque control until automatic_error_recovery, as a reflex would."""
        self.finish()
        self._lost_in_row = 0
        if lost:
            self._armed = False

    def _write_and_read(self) -> pylibfranka.RobotState:
        control = self._control
        assert control is not None
        try:
            control.writeOnce(pylibfranka.Torques(self._tau.tolist()))
            raw, _ = control.readOnce()
        except pylibfranka.ControlException as exc:  # the robot ended the motion: a reflex
            self._control, self._armed = None, False
            print(f"{SERVICE}: the robot ended the motion: {exc}", file=sys.stderr, flush=True)
            return self._robot.read_once()
        return raw

    def finish(self) -> None:
        """End torque control with the last torque, as libfranka's motion_finished."""
        control, self._control = self._control, None
        if control is None:
            return
        last = pylibfranka.Torques(self._tau.tolist())
        last.motion_finished = True
        try:
            control.writeOnce(last)
        except FRANKA_ERRORS as exc:
            print(f"{SERVICE}: ending the motion: {_named(exc)}", file=sys.stderr, flush=True)

    def set_collision_behavior(self, behavior: CollisionBehavior) -> None:
        """Thresholds for contact and collision (ValueError on invalid ones; FciError when
        the robot refuses, e.g. while a motion runs)."""
        thresholds = CollisionThresholds.from_message(behavior)
        try:
            self._robot.set_collision_behavior(
                thresholds.lower_torque.tolist(),
                thresholds.upper_torque.tolist(),
                thresholds.lower_force.tolist(),
                thresholds.upper_force.tolist(),
            )
        except FRANKA_ERRORS as exc:
            raise FciError(f"the robot refused set_collision_behavior: {_named(exc)}") from exc

    def automatic_error_recovery(self) -> None:
        """Clear a reflex and its errors; the next command resumes torque control."""
        if self._control is not None:
            return  # a motion runs: there is nothing to recover
        try:
            self._robot.automatic_error_recovery()
        except FRANKA_ERRORS as exc:
            raise FciError(f"automatic error recovery failed: {_named(exc)}") from exc
        self._armed = True


def open_fci(config: FciConfig) -> FciBackend:
    """Connect to the robot (and its hand), set the configured thresholds; FciError naming
    the address and what failed when the robot cannot be reached."""
    if config.robot_ip is None:
        raise FciError("the fci backend needs the robot's address: --robot-ip ADDRESS")
    address, realtime = config.robot_ip, config.realtime
    tried = f"FCI at {address} (TCP port 1337, realtime {realtime.value})"
    try:
        robot = pylibfranka.Robot(address, _REALTIME[realtime])
    except FRANKA_ERRORS as exc:
        hint = (
            "; the kernel has no real-time scheduling: use a PREEMPT_RT kernel, or realtime ="
            ' "ignore" for an FCI simulator'
            if isinstance(exc, pylibfranka.RealtimeException)
            else ""
        )
        raise FciError(f"cannot connect to {tried}: {_named(exc)}{hint}") from exc
    hand = open_hand(address) if config.gripper else None
    backend = FciBackend(robot, config, hand, robot.read_once())
    backend.set_collision_behavior(config.collision_behavior())
    return backend
