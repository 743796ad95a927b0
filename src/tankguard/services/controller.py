"""The controller service: RobotState in, TorqueCommand out, once per tick.

The control law is injected (control.law.ControlLaw): this shell only decodes, calls the law,
encodes and publishes, so the safety controller replaces the law and nothing else.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field

import zenoh

from tankguard.control.joint_impedance import HoldPose
from tankguard.control.law import ControlLaw
from tankguard.protocol.codec import decode
from tankguard.protocol.errors import DecodeError
from tankguard.protocol.messages import RobotMode, RobotState, TorqueCommand
from tankguard.protocol.transport import TransportConfig, TypedPublisher
from tankguard.services.errors import ServiceConfigError
from tankguard.services.runtime import ServiceRuntime

__all__ = ["CONTROL_LAWS", "ControllerConfig", "main", "run_controller"]

SERVICE = "controller"

# The laws a controller can run, by name; later issues add theirs here.
CONTROL_LAWS: dict[str, Callable[[], ControlLaw]] = {"hold": HoldPose}


@dataclass(frozen=True)
class ControllerConfig:
    """robot: the robot's name in the key space; law: a name of CONTROL_LAWS."""

    robot: str = "panda"
    law: str = "hold"
    transport: TransportConfig = field(default_factory=TransportConfig)

    def __post_init__(self) -> None:
        if self.law not in CONTROL_LAWS:
            raise ServiceConfigError(
                f"controller.law {self.law!r} is not known: valid are {sorted(CONTROL_LAWS)}"
            )


def _latest(subscriber: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]]) -> zenoh.Sample:
    """Block for a state, then skip any backlog: a late controller answers the newest tick."""
    sample = subscriber.handler.recv()
    while (newer := subscriber.handler.try_recv()) is not None:
        sample = newer
    return sample


def run_controller(runtime: ServiceRuntime, law: ControlLaw) -> None:
    """The loop: answer every state until the runtime stops."""
    keys = runtime.keys
    states = runtime.session.declare_subscriber(keys.state, zenoh.handlers.FifoChannel(256))
    commands = TypedPublisher(runtime.session, keys.command, TorqueCommand, realtime=True)
    runtime.announce_alive()
    warned_mode: int | None = None
    while not runtime.stop.is_set():
        sample = _latest(states)
        try:
            state = decode(sample.payload.to_bytes(), RobotState)
        except DecodeError as exc:
            print(f"{SERVICE}: ignored a state: {exc}", file=sys.stderr, flush=True)
            continue
        if state.robot_mode not in {RobotMode.MOVE, warned_mode}:
            active = ", ".join(state.current_errors.active()) or "none"
            print(
                f"{SERVICE}: robot in mode {state.mode.name} at tick {state.seq}, errors: {active}",
                file=sys.stderr,
                flush=True,
            )
        warned_mode = state.robot_mode
        commands.put(TorqueCommand(seq=state.seq, tau_d=law.tick(state)))


def main(config: ControllerConfig) -> int:
    """Run the controller service until SIGINT/SIGTERM; the exit code."""
    law = CONTROL_LAWS[config.law]()
    with ServiceRuntime(SERVICE, config.robot, config.transport) as runtime:
        return runtime.run(lambda: run_controller(runtime, law))
