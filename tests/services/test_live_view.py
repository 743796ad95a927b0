"""`tankguard view` on a running stack, read by a real WebSocket client speaking Foxglove's
protocol (the websockets package): the channels with their schemas, the messages decoded, the
thinning to the stated rate, the URDF and its meshes served as assets."""

from __future__ import annotations

import asyncio
import itertools
import json
import re
import struct
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from foxglove.messages import LogLevel

from tankguard.control.plan import save_plan
from tankguard.control.task_loader import default_task
from tankguard.protocol.codec import decode, schema_text, typename_of
from tankguard.protocol.description import panda_urdf_path
from tankguard.protocol.messages import RobotState, SafetyEvent, SafetyEventKind
from tankguard.protocol.robot import Q_START
from tankguard.protocol.toml_config import dump_toml
from tankguard.services.live_view import (
    events_log_topic,
    human_topic,
    plan_topic,
    resolve_asset,
    safety_log,
    transforms_topic,
    urdf_uri,
)
from tankguard.services.plan_overlay import OVERLAY_SCHEMA
from tankguard.sim_robot.config import SimConfig
from tankguard.sim_robot.human import HumanContact
from tests.support.foxglove_client import SUBPROTOCOL, connect, free_port
from tests.support.plans import synthetic_plan
from tests.support.stack import stop, tankguard_command

_WINDOW_S = 2.0  # how long the client listens once subscribed
_RATE_HZ = 50.0
_STATE_TOPIC = "tankguard/panda/state"
_MESH = "robots/panda_description/meshes/collision/link0.stl"


@dataclass
class Seen:
    """What the client saw: the channels by id, the messages by channel, the assets by id."""

    server: dict[str, Any] = field(default_factory=dict)
    channels: dict[int, dict[str, Any]] = field(default_factory=dict)
    messages: dict[int, list[bytes]] = field(default_factory=dict)
    assets: dict[int, tuple[int, bytes]] = field(default_factory=dict)


async def _watch(port: int, expected_topics: set[str], assets: list[str]) -> Seen:
    seen = Seen()
    deadline = time.monotonic() + 90.0  # the stack's start: MuJoCo, pinocchio, the plan's model
    ws = await connect(port, 90.0)
    async with ws:
        assert ws.subprotocol == SUBPROTOCOL
        listening_until: float | None = None
        while listening_until is None or time.monotonic() < listening_until:
            assert time.monotonic() < deadline, f"advertised only {seen.channels}"
            try:
                frame = await asyncio.wait_for(ws.recv(), 1.0)
            except TimeoutError:
                continue
            if isinstance(frame, str):
                message = json.loads(frame)
                if message["op"] == "serverInfo":
                    seen.server = message
                elif message["op"] == "advertise":
                    new = [c for c in message["channels"] if c["id"] not in seen.channels]
                    seen.channels.update({c["id"]: c for c in new})
                    subscriptions = [{"id": c["id"], "channelId": c["id"]} for c in new]
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
                topics = {c["topic"] for c in seen.channels.values()}
                if listening_until is None and expected_topics <= topics:
                    listening_until = time.monotonic() + _WINDOW_S
                    for i, uri in enumerate(assets):
                        request = {"op": "fetchAsset", "uri": uri, "requestId": i}
                        await ws.send(json.dumps(request))
            elif frame[0] == 0x01:  # message data: subscription id, log time, payload
                (subscription,) = struct.unpack_from("<I", frame, 1)
                seen.messages.setdefault(subscription, []).append(bytes(frame[13:]))
            elif frame[0] == 0x04:  # fetch asset response: id, status, error, data
                request, status, error_length = struct.unpack_from("<IBI", frame, 1)
                seen.assets[request] = (status, bytes(frame[10 + error_length :]))
    return seen


@pytest.mark.slow
def test_a_foxglove_client_sees_the_running_stack_live(tmp_path: Path) -> None:
    port = free_port()
    command = tankguard_command(
        "up", "--ticks", "60000", "--view", str(port), "-o", str(tmp_path / "run.mcap"),
        "--config", str(_monitored_plan(tmp_path)),
    )  # fmt: skip
    up = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    expected = {
        _STATE_TOPIC,
        "tankguard/panda/command",
        transforms_topic("panda"),
        events_log_topic("panda"),
        plan_topic("panda"),
        human_topic("panda"),
    }
    mesh = f"package://example-robot-data/{_MESH}"
    outside = "package://example-robot-data/../../../../../etc/hostname"
    try:
        seen = asyncio.run(_watch(port, expected, [urdf_uri(), mesh, outside]))
    finally:
        stop(up)
    _, stderr = up.communicate()

    by_topic = {c["topic"]: c for c in seen.channels.values()}
    state = by_topic[_STATE_TOPIC]
    assert (state["encoding"], state["schemaEncoding"]) == ("cdr", "ros2msg")
    assert state["schemaName"] == typename_of(RobotState)
    assert state["schema"] == schema_text(typename_of(RobotState))
    assert by_topic[events_log_topic("panda")]["schemaName"] == "foxglove.Log"
    transforms = by_topic[transforms_topic("panda")]
    assert (transforms["schemaName"], transforms["encoding"]) == (
        "foxglove.FrameTransforms",
        "protobuf",
    )
    # the states arrive as CDR that decodes, in order, thinned: far fewer than the robot's ticks
    states = [decode(payload, RobotState) for payload in seen.messages[state["id"]]]
    assert len(states) >= 5
    seqs = [s.seq for s in states]
    assert seqs == sorted(seqs)
    assert min(b - a for a, b in itertools.pairwise(seqs)) > 1
    # at most rate_hz a second (a second's worth of slack for the client's own timing)
    assert len(states) <= _RATE_HZ * (_WINDOW_S + 1.0)
    # every link's transform, the TCP's too, in each message of the transforms
    links = seen.messages[transforms["id"]]
    assert links
    assert all(b"panda_link7" in m and b"panda_hand_tcp" in m for m in links)
    # the plan's overlay, as JSON: q* and the command's parts per joint, at the states shown
    plan = by_topic[plan_topic("panda")]
    assert plan["encoding"] == "json"
    assert json.loads(plan["schema"]) == OVERLAY_SCHEMA
    overlays = [json.loads(payload) for payload in seen.messages[plan["id"]]]
    assert len(overlays) >= 5
    assert all(len(o["q_star"]) == len(o["tau_task_free"]) == 7 for o in overlays)
    # one at each state shown (bar the edges of the client's window)
    assert len({o["seq"] for o in overlays} & set(seqs)) >= len(overlays) - 2
    times = [o["task_time"] for o in overlays]
    assert times == sorted(times)
    assert all(b"plan_tcp" in m and b"virtual_frame" in m for m in links[-3:])
    # the hand, as scene entities, once it is in the scene (appearing at 0.3 s)
    human = by_topic[human_topic("panda")]
    assert human["schemaName"] == "foxglove.SceneUpdate"
    assert any(b"world" in m for m in seen.messages[human["id"]])
    # the URDF and a mesh it names are served; a path out of the package is not
    assert seen.assets[0] == (0, panda_urdf_path().read_bytes())
    assert seen.assets[1][0] == 0
    assert len(seen.assets[1][1]) > 1000
    assert seen.assets[2][0] == 1
    # the view tells what it thinned: the states shown of those received
    shown = re.search(r"view: shown .*tankguard/panda/state: (\d+) of (\d+)", stderr)
    assert shown is not None, stderr
    assert int(shown[1]) < int(shown[2])


def _monitored_plan(directory: Path) -> Path:
    """A config whose controller plays a small synthetic plan of the shipped task through the
    tanks, monitoring only (no budget): TankStates, and a plan to overlay; and a human's hand
    in the sim."""
    task = default_task()
    plan = synthetic_plan(task.duration, task_hash=task.content_hash, centre=Q_START, swing=0.05)
    save_plan(plan, directory / "plan.npz")
    settings = directory / "view.toml"
    # A hand standing out of the arm's reach: the sim's human truth, drawn in the scene.
    hand = HumanContact("hand", (0.0, 0.7, 0.3), (0.0, -1.0, 0.0), 0.3, 0.3, constrained=True)
    tables = {
        "controller": {"law": "monitor", "plan": str(directory / "plan.npz")},
        "robot_server.sim": SimConfig(human=hand).to_mapping(),
    }
    settings.write_text(dump_toml(tables), encoding="utf-8")
    return settings


def test_an_asset_out_of_the_robots_description_is_refused() -> None:
    assert resolve_asset(urdf_uri()) == panda_urdf_path().read_bytes()
    assert resolve_asset("package://example-robot-data/robots/none.urdf") is None
    assert resolve_asset("package://other/robots/panda_description/urdf/panda.urdf") is None
    assert resolve_asset("package://example-robot-data/../../../etc/passwd") is None
    assert resolve_asset("file:///etc/passwd") is None


def test_a_safety_event_is_a_log_line_naming_what_and_where() -> None:
    event = SafetyEvent(
        seq=4170,
        time=4_170_000_000,
        task_time=3_877_000_000,
        kind=SafetyEventKind.COLLISION_DETECTED,
        mode=1,
        joints=np.array([False, True, False, True, False, False, False]),
        energy=np.full(7, 0.65),
        kinetic_energy=0.0123,
        plan_hash="p",
        task_hash="t",
    )
    # foxglove.Log is opaque in Python: read its protobuf (level is field 2, message field 3)
    encoded = safety_log(event).encode()
    text = b"collision detected on joints [2, 4] at task time 3.877 s (kinetic energy 0.0123 J)"
    assert bytes([3 << 3 | 2, len(text)]) + text in encoded
    assert bytes([2 << 3, LogLevel.Error.value]) in encoded
