"""`tankguard replay FILE --view`: a recording in the live view, scrubbed from Foxglove's own
playback bar (its PlaybackControl capability): play, pause, speed, seek.

The recording's messages go through the live view's sink (live_view.FoxgloveSink: the same
channels, thinning, transforms, safety log and plan overlay as a running stack shows), each at
its log time over the playback speed. A seek restarts the recording's read at the asked time
(the MCAP index skips the chunks before it) and shows on from there; the server's clock
(broadcast_time) follows the messages shown, so Foxglove's panels draw in the recording's time.
No zenoh: the view plays the file itself.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from foxglove.websocket import (
    Capability,
    PlaybackCommand,
    PlaybackControlRequest,
    PlaybackState,
    PlaybackStatus,
    ServerListener,
    WebSocketServer,
)

from tankguard.recording import RecordedMessage, read_messages, recording_time_range
from tankguard.services.errors import ServiceConfigError
from tankguard.services.live_view import FoxgloveSink, ViewConfig, start_view_server, urdf_uri

__all__ = ["Playback", "PlaybackConfig", "main", "serve_recording"]

SERVICE = "view"
_TIME_EVERY_NS: Final = 20_000_000  # the server's clock to the clients, at most 50 times a second
_IDLE_WAIT_S: Final = 0.05  # paused or ended: how often the player looks for a request


@dataclass(frozen=True)
class PlaybackConfig:
    """recording: the MCAP file; speed: the playback's speed at the start (1: real time);
    view: the live view's settings (its port, rate, plan overlay)."""

    recording: Path
    speed: float = 1.0
    view: ViewConfig = field(default_factory=ViewConfig)

    def __post_init__(self) -> None:
        if not (0.0 < self.speed <= 1000.0):
            raise ServiceConfigError(f"the playback speed must be in (0, 1000], got {self.speed}")


class Playback(ServerListener):
    """The player: its state, changed by Foxglove's requests (on the server's thread) and read
    by the player's loop (run)."""

    def __init__(self, path: Path, start_ns: int, end_ns: int, speed: float) -> None:
        self._path = path
        self._start_ns, self._end_ns = start_ns, end_ns
        self._lock = threading.Condition()
        self._playing = True
        self._speed = speed
        self._seek_to: int | None = start_ns
        self._position_ns = start_ns
        self._ended = False
        self._rebase = False  # a request changed the pace: the loop re-anchors its clock
        self.server: WebSocketServer | None = None
        self.shown = 0

    # -- Foxglove's requests (the ServerListener protocol) -----------------------------------

    def on_playback_control_request(self, request: PlaybackControlRequest) -> PlaybackState:
        """Play or pause, at a speed, after a seek if one is asked for."""
        with self._lock:
            self._playing = request.playback_command == PlaybackCommand.Play
            if request.playback_speed > 0.0:
                self._speed = float(request.playback_speed)
            seek = request.seek_time
            if seek is not None:
                self._seek_to = min(max(int(seek), self._start_ns), self._end_ns)
                self._position_ns = self._seek_to
                self._ended = False
            self._rebase = True
            self._lock.notify_all()
            return self._state(did_seek=seek is not None, request_id=request.request_id)

    def _state(self, *, did_seek: bool, request_id: str | None) -> PlaybackState:
        if self._ended:
            status = PlaybackStatus.Ended
        else:
            status = PlaybackStatus.Playing if self._playing else PlaybackStatus.Paused
        return PlaybackState(
            status=status,
            current_time=self._position_ns,
            playback_speed=self._speed,
            did_seek=did_seek,
            request_id=request_id,
        )

    # -- the player's loop -------------------------------------------------------------------

    def run(self, sink: FoxgloveSink) -> None:
        """Show the recording through sink as the requests say, until interrupted (at its end
        it waits for a seek)."""
        messages: Iterator[RecordedMessage] = iter(())
        anchor_wall, anchor_log = time.monotonic_ns(), self._start_ns
        last_time_sent = 0
        pending: RecordedMessage | None = None
        while True:
            with self._lock:
                if self._seek_to is not None:
                    messages = read_messages(self._path, start_ns=self._seek_to)
                    anchor_wall, anchor_log = time.monotonic_ns(), self._seek_to
                    self._seek_to, pending = None, None
                if not self._playing or self._ended:
                    self._lock.wait(_IDLE_WAIT_S)
                    continue
                if self._rebase:
                    anchor_wall, anchor_log = time.monotonic_ns(), self._position_ns
                    self._rebase = False
                speed = self._speed
            if pending is None:
                pending = next(messages, None)
                if pending is None:
                    self._end()
                    continue
            due = anchor_wall + round((pending.log_time_ns - anchor_log) / speed)
            wait_ns = due - time.monotonic_ns()
            if wait_ns > 0:
                with self._lock:  # woken early by a request
                    self._lock.wait(min(wait_ns * 1e-9, _IDLE_WAIT_S))
                continue
            sink.write(pending.topic, pending.typename, pending.payload, pending.log_time_ns)
            self.shown += 1
            with self._lock:
                self._position_ns = pending.log_time_ns
            if self.server is not None and pending.log_time_ns - last_time_sent >= _TIME_EVERY_NS:
                self.server.broadcast_time(pending.log_time_ns)
                last_time_sent = pending.log_time_ns
            pending = None

    def _end(self) -> None:
        with self._lock:
            self._ended = True
            self._position_ns = self._end_ns
            state = self._state(did_seek=False, request_id=None)
        if self.server is not None:
            self.server.broadcast_playback_state(state)


def serve_recording(config: PlaybackConfig) -> int:
    """Serve the recording to Foxglove until stop is set (SIGINT/SIGTERM in the CLI)."""
    view = config.view
    overlaid = view.overlaid_plan()
    start_ns, end_ns = recording_time_range(config.recording)
    player = Playback(config.recording, start_ns, end_ns, config.speed)
    context, server = start_view_server(
        view,
        f"tankguard {view.robot_name}: {config.recording.name}",
        capabilities=[Capability.Time],
        server_listener=player,
        playback_time_range=(start_ns, end_ns),
    )
    player.server = server
    print(
        f"{SERVICE}: {config.recording} ({(end_ns - start_ns) * 1e-9:.1f} s) on Foxglove's "
        f"WebSocket ws://{view.host}:{server.port}, scrubbed from its playback bar (URDF "
        f"{urdf_uri()})",
        file=sys.stderr,
        flush=True,
    )
    sink = FoxgloveSink(context, view.robot_name, view.rate_hz, overlaid)
    try:
        player.run(sink)
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM (main): a stop
        pass
    finally:
        server.stop()
    print(f"{SERVICE}: showed {player.shown} messages of the recording", file=sys.stderr)
    return 0


def main(config: PlaybackConfig) -> int:
    """Serve the recording until SIGINT/SIGTERM; the exit code."""
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # a stop as Ctrl-C: clean
    return serve_recording(config)
