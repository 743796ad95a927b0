"""The live view: every message under tankguard/<name>/** to Foxglove, live, over its WebSocket.

A foxglove-sdk WebSocket server on loopback (port 8765 by default) gets every topic the
recorder would write, on a channel of its own with its ros2msg schema and its CDR bytes
unchanged (Foxglove decodes CDR itself: nothing is transcoded), a Bundle as the messages it
carries. It takes the recorder's receive loop (services.recorder.run_recorder) with a sink of
its own. A screen shows no 1 kHz: a topic faster than `rate_hz` (50 Hz by default) is thinned
to it by wall clock, and the slower ones (safety events, the hand, the truth at 100 Hz when
thinned to 50) pass as they come. Beside them, what the 3D panel needs to draw the robot: the
transforms of every link of the URDF in the `world` frame (FrameTransforms, from the thinned
RobotStates and the hand's last width, by pinocchio on the same URDF), each safety event as a
line of Foxglove's log (foxglove.Log: what happened, on which joints, at which task time), and
the sim's human body part and the force on it as scene entities (services.human_scene), the
plan's overlay (services.plan_overlay) when given the plan, and the URDF and its meshes served
as `package://` assets (the shipped layout, docs/foxglove/tankguard.json,
services.foxglove_layout, loads the URDF from there).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Final

import foxglove
import numpy as np
import pinocchio as pin
from foxglove.channels import FrameTransformsChannel, LogChannel, SceneUpdateChannel
from foxglove.messages import (
    FrameTransform,
    FrameTransforms,
    Log,
    LogLevel,
    Quaternion,
    Timestamp,
    Vector3,
)
from foxglove.websocket import Capability, ServerListener, WebSocketServer

from tankguard.control.laws import LawFiles
from tankguard.control.plan import Plan
from tankguard.control.task_schema import Task
from tankguard.protocol.codec import decode, typename_of
from tankguard.protocol.description import panda_description_dir, panda_urdf_path
from tankguard.protocol.keys import ALL, DEFAULT_ROBOT_NAME
from tankguard.protocol.messages import (
    GripperState,
    RobotState,
    SafetyEvent,
    SafetyEventKind,
    SimHumanTruth,
    TankState,
)
from tankguard.protocol.robot import (
    ARM_JOINT_NAMES,
    FINGER_JOINT_NAMES,
    HAND_MAX_WIDTH,
    TCP_FRAME,
    Vector,
)
from tankguard.protocol.transport import TransportConfig
from tankguard.protocol.validation import boolean, number, path, reraised, string
from tankguard.recording import (
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    UnknownTypeError,
    tankguard_schemas,
)
from tankguard.services.errors import ServiceConfigError
from tankguard.services.human_scene import human_scene
from tankguard.services.plan_overlay import OVERLAY_SCHEMA, PlanOverlay
from tankguard.services.recorder import run_recorder
from tankguard.services.runtime import ServiceRuntime

__all__ = [
    "DESCRIPTION_PACKAGE",
    "WORLD_FRAME",
    "FoxgloveSink",
    "LinkTransforms",
    "ViewConfig",
    "events_log_topic",
    "human_topic",
    "main",
    "plan_topic",
    "resolve_asset",
    "safety_log",
    "start_view_server",
    "transforms_topic",
    "urdf_uri",
]

SERVICE = "view"
WORLD_FRAME: Final = "world"
# example-robot-data's URDF names its meshes package://example-robot-data/...; its share
# directory is that package.
DESCRIPTION_PACKAGE: Final = "example-robot-data"
_STATE: Final = typename_of(RobotState)
_GRIPPER: Final = typename_of(GripperState)
_EVENT: Final = typename_of(SafetyEvent)
_TANKS: Final = typename_of(TankState)
_HUMAN: Final = typename_of(SimHumanTruth)
PLAN_TCP_FRAME: Final = "plan_tcp"  # the TCP where the plan has it (at q*)
VIRTUAL_FRAME: Final = "virtual_frame"  # where the plan's Cartesian spring pulls
_EVENT_LEVEL: Final = {
    SafetyEventKind.STARTED: LogLevel.Info,
    SafetyEventKind.COLLISION_DETECTED: LogLevel.Error,
    SafetyEventKind.DRAIN_STARTED: LogLevel.Warning,
    SafetyEventKind.COMPLIANT: LogLevel.Warning,
}


def _package_root() -> Path:
    """example-robot-data's share directory (the package's root for package:// URIs)."""
    return panda_description_dir().parents[1]


def urdf_uri() -> str:
    """The Panda URDF's package:// URI, as the layout's 3D panel asks for it."""
    relative = PurePosixPath(panda_urdf_path().relative_to(_package_root()).as_posix())
    return f"package://{DESCRIPTION_PACKAGE}/{relative}"


def transforms_topic(robot_name: str) -> str:
    """The topic of the links' transforms (the view's own, never on zenoh)."""
    return f"tankguard/{robot_name}/view/transforms"


def human_topic(robot_name: str) -> str:
    """The topic of the sim's human body part as scene entities (the view's own)."""
    return f"tankguard/{robot_name}/view/human"


def plan_topic(robot_name: str) -> str:
    """The topic of the plan's overlay, q* and the command's parts (the view's own)."""
    return f"tankguard/{robot_name}/view/plan"


def events_log_topic(robot_name: str) -> str:
    """The topic of the safety events as log lines (the view's own, never on zenoh)."""
    return f"tankguard/{robot_name}/view/safety_log"


def safety_log(event: SafetyEvent) -> Log:
    """A safety event as a line of Foxglove's log."""
    kind = SafetyEventKind(event.kind)
    joints = [j + 1 for j, outside in enumerate(event.joints) if outside]
    where = f" on joints {joints}" if joints else ""
    text = (
        f"{kind.name.lower().replace('_', ' ')}{where} at task time {event.task_time * 1e-9:.3f} s"
        f" (kinetic energy {event.kinetic_energy:.4f} J)"
    )
    stamp = Timestamp(sec=event.time // 1_000_000_000, nsec=event.time % 1_000_000_000)
    return Log(timestamp=stamp, level=_EVENT_LEVEL[kind], message=text, name="tankguard safety")


def resolve_asset(uri: str) -> bytes | None:
    """The file a package:// URI of the robot's description names, None for anything else
    (another package, a path out of the package, a missing file)."""
    prefix = f"package://{DESCRIPTION_PACKAGE}/"
    if not uri.startswith(prefix):
        return None
    root = _package_root().resolve()
    path = (root / uri[len(prefix) :]).resolve()
    if not path.is_relative_to(root) or not path.is_file():
        return None
    return path.read_bytes()


@dataclass(frozen=True)
class ViewConfig:
    """host, port: the WebSocket server's (loopback by default; 0: a free port); rate_hz: the
    most messages a second a topic is shown at; key: what to show. plan_overlay: also show
    the plan the controller plays (plan_overlay module) from the files task and plan name
    (None: the shipped task, the task's plan in the plan cache)."""

    robot_name: str = DEFAULT_ROBOT_NAME
    host: str = "127.0.0.1"
    port: int = 8765
    rate_hz: float = 50.0
    key: str = ALL
    plan_overlay: bool = False
    task: Path | None = None
    plan: Path | None = None
    transport: TransportConfig = field(default_factory=TransportConfig)

    def __post_init__(self) -> None:
        with reraised(ServiceConfigError.from_validation):
            string("view.robot_name", self.robot_name)
            string("view.host", self.host)
            number("view.rate_hz", self.rate_hz, minimum=0.1, maximum=1000.0)
            boolean("view.plan_overlay", self.plan_overlay)
            for name in ("task", "plan"):
                if getattr(self, name) is not None:
                    object.__setattr__(self, name, path(f"view.{name}", getattr(self, name)))
        if not 0 <= self.port <= 65535:
            raise ServiceConfigError(f"view.port must be in 0..65535, got {self.port}")

    def overlaid_plan(self) -> tuple[Plan, Task] | None:
        """The plan to overlay and its task (None without plan_overlay); LawSetupError or
        the plan's and the task's own errors when they cannot be loaded."""
        if not self.plan_overlay:
            return None
        files = LawFiles(task=self.task, plan=self.plan)
        task = files.task_of()
        return files.plan_of(task), task


class LinkTransforms:
    """Every URDF link's pose in the world frame at the arm's q and the hand's width."""

    def __init__(self) -> None:
        self._model = pin.buildModelFromUrdf(str(panda_urdf_path()))
        self._data = self._model.createData()
        self._q = pin.neutral(self._model)
        self._arm = [self._model.joints[self._model.getJointId(n)].idx_q for n in ARM_JOINT_NAMES]
        self._fingers = [
            self._model.joints[self._model.getJointId(n)].idx_q for n in FINGER_JOINT_NAMES
        ]
        self._links = [
            (i, frame.name)
            for i, frame in enumerate(self._model.frames)
            if frame.type == pin.FrameType.BODY
        ]
        self._tcp = self._model.getFrameId(TCP_FRAME)
        self._tcp_data = self._model.createData()
        self.width = HAND_MAX_WIDTH

    def tcp(self, q: Vector) -> Vector:
        """The TCP's 4x4 pose at the arm's q [rad] (the hand's width does not move it)."""
        q_full = pin.neutral(self._model)
        q_full[self._arm] = q
        pin.framesForwardKinematics(self._model, self._tcp_data, q_full)
        pose: Vector = self._tcp_data.oMf[self._tcp].homogeneous
        return pose

    def at(
        self, q: Vector, time_ns: int, extra: dict[str, Vector] | None = None
    ) -> FrameTransforms:
        """The links' transforms at the arm's q [rad], stamped time_ns; extra: more frames in
        the world frame, by name, as 4x4 poses."""
        self._q[self._arm] = q
        self._q[self._fingers] = self.width / 2.0
        pin.framesForwardKinematics(self._model, self._data, self._q)
        stamp = Timestamp(sec=time_ns // 1_000_000_000, nsec=time_ns % 1_000_000_000)
        poses = [(name, self._data.oMf[index].homogeneous) for index, name in self._links]
        poses += list((extra or {}).items())
        transforms = []
        for name, pose in poses:
            p = pose[:3, 3]
            x, y, z, w = pin.Quaternion(pose[:3, :3]).coeffs()
            transforms.append(
                FrameTransform(
                    timestamp=stamp,
                    parent_frame_id=WORLD_FRAME,
                    child_frame_id=name,
                    translation=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                    rotation=Quaternion(x=float(x), y=float(y), z=float(z), w=float(w)),
                )
            )
        return FrameTransforms(transforms=transforms)


class FoxgloveSink:
    """A RecordingSink that shows instead of writing: each topic on its Foxglove channel,
    thinned to rate_hz, and the links' transforms from the states shown; with the plan the
    controller plays (and its task), the plan's overlay at those states (plan_topic) and its
    frames in the transforms."""

    def __init__(
        self,
        context: foxglove.Context,
        robot_name: str,
        rate_hz: float,
        plan: tuple[Plan, Task] | None = None,
    ) -> None:
        self._context = context
        self._period_ns = round(1e9 / rate_hz)
        self._channels: dict[tuple[str, str], foxglove.Channel] = {}
        self._last_ns: dict[tuple[str, str], int] = {}
        self._schemas = tankguard_schemas()
        self._links = LinkTransforms()
        self._transforms = FrameTransformsChannel(transforms_topic(robot_name), context=context)
        self._events = LogChannel(events_log_topic(robot_name), context=context)
        self._human = SceneUpdateChannel(human_topic(robot_name), context=context)
        self._overlay = None if plan is None else PlanOverlay(*plan, self._links.tcp)
        self._plan = foxglove.Channel(
            plan_topic(robot_name), schema=OVERLAY_SCHEMA, context=context
        )
        self.shown: dict[str, int] = {}
        self.thinned: dict[str, int] = {}

    def _channel(self, topic: str, typename: str) -> foxglove.Channel:
        channel = self._channels.get((topic, typename))
        if channel is None:
            text = self._schemas.get(typename)
            if text is None:
                raise UnknownTypeError(f"no schema for type {typename!r} on {topic!r}")
            schema = foxglove.Schema(name=typename, encoding=SCHEMA_ENCODING, data=text.encode())
            channel = foxglove.Channel(
                topic, schema=schema, message_encoding=MESSAGE_ENCODING, context=self._context
            )
            self._channels[(topic, typename)] = channel
        return channel

    def write(
        self,
        topic: str,
        typename: str,
        payload: bytes | bytearray | memoryview,
        log_time_ns: int,
        publish_time_ns: int | None = None,
    ) -> None:
        """Show one message unless its topic was shown within the period (UnknownTypeError
        for a type with no schema; DecodeError for a malformed state or hand state)."""
        channel = self._channel(topic, typename)
        if typename == _GRIPPER:  # rare: every one counts for the fingers' width
            self._links.width = decode(bytes(payload), GripperState).width
        elif typename == _EVENT:  # rare: every one is told
            self._events.log(safety_log(decode(bytes(payload), SafetyEvent)), log_time=log_time_ns)
        now = time.monotonic_ns()
        key = (topic, typename)
        if now - self._last_ns.get(key, now - self._period_ns) < self._period_ns:
            self.thinned[topic] = self.thinned.get(topic, 0) + 1
            return
        self._last_ns[key] = now
        channel.log(bytes(payload), log_time=log_time_ns)
        self.shown[topic] = self.shown.get(topic, 0) + 1
        if typename == _TANKS and self._overlay is not None:
            self._overlay.tanks(decode(bytes(payload), TankState))
        elif typename == _STATE:
            self._show_state(decode(bytes(payload), RobotState), log_time_ns)
        elif typename == _HUMAN:
            scene = human_scene(decode(bytes(payload), SimHumanTruth), WORLD_FRAME)
            self._human.log(scene, log_time=log_time_ns)

    def _show_state(self, state: RobotState, log_time_ns: int) -> None:
        """The links' transforms at a shown state, and the plan's overlay once it has a clock."""
        overlay = None if self._overlay is None else self._overlay.sample(state)
        extra: dict[str, Vector] = {}
        if overlay is not None and self._plan is not None:
            sample, frames = overlay
            self._plan.log(dict(sample), log_time=log_time_ns)
            extra = {PLAN_TCP_FRAME: frames.tcp_plan, VIRTUAL_FRAME: frames.virtual}
        transforms = self._links.at(np.asarray(state.q), log_time_ns, extra)
        self._transforms.log(transforms, log_time=log_time_ns)

    def flush_if_due(self, now_ns: int | None = None) -> bool:
        """Nothing waits: every message shown is sent as it comes."""
        return False


def start_view_server(
    config: ViewConfig,
    name: str,
    *,
    capabilities: list[Capability] | None = None,
    server_listener: ServerListener | None = None,
    playback_time_range: tuple[int, int] | None = None,
) -> tuple[foxglove.Context, WebSocketServer]:
    """A context and its WebSocket server on config's host and port, serving the robot's
    description as assets: the live view's, and a recording's (services.view_playback)."""
    context = foxglove.Context()
    server = foxglove.start_server(
        name=name,
        host=config.host,
        port=config.port,
        context=context,
        asset_handler=resolve_asset,
        capabilities=capabilities,
        server_listener=server_listener,
        playback_time_range=playback_time_range,
    )
    return context, server


def main(config: ViewConfig) -> int:
    """Serve the live view until SIGINT/SIGTERM."""
    overlaid = config.overlaid_plan()  # before listening: a missing plan is told at once
    context, server = start_view_server(config, f"tankguard {config.robot_name}")
    overlay = "" if overlaid is None else f"; the plan of task {overlaid[1].name!r} overlaid"
    print(
        f"{SERVICE}: Foxglove's WebSocket on ws://{config.host}:{server.port} "
        f"(topics thinned to {config.rate_hz:g} Hz; URDF {urdf_uri()}{overlay})",
        file=sys.stderr,
        flush=True,
    )
    sink = FoxgloveSink(context, config.robot_name, config.rate_hz, overlaid)
    try:
        with ServiceRuntime(SERVICE, config.robot_name, config.transport) as runtime:
            code = runtime.run(lambda: run_recorder(runtime, sink, config.key))
    finally:
        server.stop()
    shown = ", ".join(
        f"{topic}: {n} of {n + sink.thinned.get(topic, 0)}"
        for topic, n in sorted(sink.shown.items())
    )
    print(f"{SERVICE}: shown {shown or 'nothing'}", file=sys.stderr)
    return code
