"""`tankguard replay FILE --view`: a recording scrubbed from a real WebSocket client speaking
Foxglove's protocol (the websockets package), as Foxglove's playback bar does: the recording's
range advertised, pause, a seek forward and back, the end of the data."""

from __future__ import annotations

import asyncio
import json
import struct
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import websockets

from tankguard.control.guarded import GuardedController
from tankguard.control.plan import save_plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_loader import default_task
from tankguard.protocol.robot import Q_START
from tankguard.services.live_view import plan_topic
from tankguard.sim_robot.config import SimConfig
from tankguard.workflows.batch import run_in_process
from tests.support.foxglove_client import connect, free_port
from tests.support.plans import synthetic_plan
from tests.support.stack import stop, tankguard_command

_STATE_TOPIC = "tankguard/panda/state"
_TICKS = 3000  # a 3 s recording
_PLAY, _PAUSE = 0, 1  # PlaybackCommand
_PLAYING, _PAUSED, _ENDED = 0, 1, 3  # PlaybackStatus
_OP_MESSAGE, _OP_PLAYBACK_STATE = 0x01, 0x05  # the server's binary opcodes
_OP_PLAYBACK_CONTROL = 0x03  # the client's


@dataclass
class Client:
    """A Foxglove client's view of the server: channels by id, the log times received per
    topic (in order), the playback states answered."""

    ws: websockets.ClientConnection
    server: dict[str, object] = field(default_factory=dict)
    topics: dict[int, str] = field(default_factory=dict)
    log_times: dict[str, list[int]] = field(default_factory=dict)
    states: list[tuple[int, int, bool, str]] = field(default_factory=list)
    windows: dict[str, list[int]] = field(default_factory=dict)  # states' log times, by step

    async def pump(self, seconds: float) -> None:
        """Receive for this long, subscribing to every channel advertised."""
        until = time.monotonic() + seconds
        while (left := until - time.monotonic()) > 0:
            try:
                frame = await asyncio.wait_for(self.ws.recv(), left)
            except TimeoutError:
                return
            if isinstance(frame, str):
                message = json.loads(frame)
                if message["op"] == "serverInfo":
                    self.server = message
                elif message["op"] == "advertise":
                    self.topics.update({c["id"]: c["topic"] for c in message["channels"]})
                    subscriptions = [
                        {"id": c["id"], "channelId": c["id"]} for c in message["channels"]
                    ]
                    await self.ws.send(
                        json.dumps({"op": "subscribe", "subscriptions": subscriptions})
                    )
            elif frame[0] == _OP_MESSAGE:
                subscription, log_time = struct.unpack_from("<IQ", frame, 1)
                self.log_times.setdefault(self.topics[subscription], []).append(log_time)
            elif frame[0] == _OP_PLAYBACK_STATE:
                status, current, _, did_seek, length = struct.unpack_from("<BQfBI", frame, 1)
                request = frame[19 : 19 + length].decode()
                self.states.append((status, current, bool(did_seek), request))

    async def request(self, command: int, speed: float, seek_ns: int | None, name: str) -> None:
        header = struct.pack("<BBfBQI", _OP_PLAYBACK_CONTROL, command, speed, seek_ns is not None,
                             seek_ns or 0, len(name))  # fmt: skip
        await self.ws.send(header + name.encode())

    def answer(self, name: str) -> tuple[int, int, bool, str]:
        return next(state for state in self.states if state[3] == name)

    def states_after(self, count: int) -> list[int]:
        """The log times of the states received after the first count of them."""
        return self.log_times.get(_STATE_TOPIC, [])[count:]


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A 3 s monitor-only run of a small synthetic plan, and that plan's file."""
    directory = tmp_path_factory.mktemp("playback")
    model = RobotModel()
    task = default_task(model=model)
    plan = synthetic_plan(task.duration, task_hash=task.content_hash, centre=Q_START, swing=0.05)
    save_plan(plan, directory / "plan.npz")
    law = GuardedController(plan, task, None, model, react=False)
    run_in_process(
        law, SimConfig(seed=0, world=task.environment), directory / "run.mcap", ticks=_TICKS
    )
    return directory / "run.mcap", directory / "plan.npz"


async def _scrub(port: int) -> Client:
    ws = await connect(port, 60.0)
    async with ws:
        client = Client(ws)
        await client.pump(1.0)  # playing from the start, at real time
        await client.request(_PAUSE, 1.0, None, "pause")
        await client.pump(0.3)  # the answer, and what was already under way
        paused_with = len(client.log_times[_STATE_TOPIC])
        await client.pump(0.7)
        client.windows["paused"] = client.states_after(paused_with)
        seen = len(client.log_times[_STATE_TOPIC])
        await client.request(_PLAY, 1.0, 2_500_000_000, "forward")
        await client.pump(1.0)  # 0.5 s of data left: it ends
        client.windows["forward"] = client.states_after(seen)
        seen = len(client.log_times[_STATE_TOPIC])
        await client.request(_PLAY, 2.0, 200_000_000, "back")
        await client.pump(0.5)
        client.windows["back"] = client.states_after(seen)
    return client


@pytest.mark.slow
def test_a_recording_is_scrubbed_from_foxglove(recording: tuple[Path, Path]) -> None:
    path, plan = recording
    port = free_port()
    command = tankguard_command("replay", str(path), "--view", str(port), "--plan", str(plan))
    view = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    try:
        client = asyncio.run(_scrub(port))
    finally:
        stop(view)
    _, stderr = view.communicate()

    # The recording's range, and the capability that makes Foxglove show its playback bar.
    assert {"playbackControl", "time"} <= set(client.server["capabilities"])  # type: ignore[arg-type]
    assert client.server["dataStartTime"] == {"sec": 0, "nsec": 0}
    assert client.server["dataEndTime"] == {"sec": 3, "nsec": 0}
    # Playing at real time: a second of it, thinned (50 Hz), in order.
    first = client.log_times[_STATE_TOPIC][:10]
    assert first == sorted(first)
    assert first[0] < 200_000_000
    # Paused: answered, and nothing new after what was under way.
    status, paused_at, _, _ = client.answer("pause")
    assert status == _PAUSED
    assert 500_000_000 < paused_at < 1_600_000_000
    assert client.windows["paused"] == []
    # A seek forward: answered as a seek, and on from there, to the end of the data.
    status, at, did_seek, _ = client.answer("forward")
    assert (status, at, did_seek) == (_PLAYING, 2_500_000_000, True)
    forward = client.windows["forward"]
    assert forward
    assert min(forward) >= 2_500_000_000
    assert any(state[0] == _ENDED and state[3] == "" for state in client.states)
    # A seek back after the end: it plays again from there.
    status, at, did_seek, _ = client.answer("back")
    assert (status, at, did_seek) == (_PLAYING, 200_000_000, True)
    back = client.windows["back"]
    assert back
    assert min(back) < 1_000_000_000
    # The plan overlaid along the way, and the view says what it showed.
    assert client.log_times[plan_topic("panda")]
    assert "messages of the recording" in stderr
