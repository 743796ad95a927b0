"""Microseconds per McapWriter.write for ~1.6 KB RobotStates at 3,000 messages/s (not a test).

Run: .venv/bin/python tests/recording/bench_writer.py [messages]

The writer's clock is advanced by 333 us per message, so chunks are cut as they would be at
3 kHz (~150 messages each at the default 50 ms) however fast the loop runs. Payloads have
random joint values, which compress about as badly as real ones.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tankguard.protocol import codec, messages
from tankguard.recording import Compression, McapWriter, WriterOptions

PERIOD_NS = 333_333  # [ns] 3 kHz


def payloads(n: int) -> list[bytes]:
    rng = np.random.default_rng(0)
    out = []
    for seq in range(n):
        state = messages.RobotState(seq=seq, time=seq * PERIOD_NS)
        for name in ("q", "q_d", "dq", "dq_d", "theta", "dtheta", "tau_j", "tau_j_d", "dtau_j"):
            setattr(state, name, rng.standard_normal(7))
        state.tau_ext_hat_filtered = rng.standard_normal(7)
        state.o_t_ee = rng.standard_normal(16)
        state.o_t_ee_d = rng.standard_normal(16)
        out.append(codec.encode(state))
    return out


class Clock:
    def __init__(self) -> None:
        self.now_ns = 0

    def __call__(self) -> int:
        return self.now_ns


def main(n: int) -> None:
    data = payloads(n)
    typename = codec.typename_of(messages.RobotState)
    print(f"{n} messages of {len(data[0])} bytes")
    with tempfile.TemporaryDirectory() as tmp:
        for compression in Compression:
            best = float("inf")
            for attempt in range(3):
                path = Path(tmp) / f"{compression.name}-{attempt}.mcap"
                clock = Clock()
                options = WriterOptions(compression=compression)
                with McapWriter(path, options, clock=clock) as writer:
                    start = time.perf_counter()
                    for i, payload in enumerate(data):
                        clock.now_ns = i * PERIOD_NS
                        writer.write("tankguard/panda/state", typename, payload, i * PERIOD_NS)
                    elapsed = time.perf_counter() - start
                best = min(best, elapsed / n * 1e6)
                size = path.stat().st_size / n
            print(
                f"{compression.name:5s} {best:5.1f} us/message (best of 3), {size:6.0f} B/message"
            )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 30_000)
