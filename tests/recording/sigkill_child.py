"""A recorder stand-in for the SIGKILL test: writes at a steady rate until it is killed.

Usage: python sigkill_child.py OUT.mcap RATE_HZ

Each tick writes one RobotState and one TorqueCommand (so 1.5 kHz ticks are 3,000 messages/s),
time-stamped with time.time_ns() as the recorder service does, and then prints
"<seq> <log time of the tick's last message>" on stdout, flushed: the parent knows exactly what
was written before it pulled the trigger.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from tankguard.protocol import codec, messages
from tankguard.recording import McapWriter

STATE_TYPE = codec.typename_of(messages.RobotState)
COMMAND_TYPE = codec.typename_of(messages.TorqueCommand)


def main(path: str, rate_hz: float) -> None:
    period_ns = int(1e9 / rate_hz)
    state = messages.RobotState(q=np.zeros(7))
    with McapWriter(path) as writer:
        print("open", flush=True)
        due = time.monotonic_ns()
        seq = 0
        while True:
            # Sleep most of the wait and spin the rest: a steady rate without burning a core.
            while (now := time.monotonic_ns()) < due:
                if due - now > 300_000:
                    time.sleep((due - now - 200_000) / 1e9)
            # After a stall, carry on from now rather than catch up with a burst.
            due = max(due, now) + period_ns
            state.seq = seq
            state.q[:] = seq
            t = time.time_ns()
            writer.write("tankguard/panda/state", STATE_TYPE, codec.encode(state), t)
            command = messages.TorqueCommand(seq=seq, tau_d=np.full(7, float(seq)))
            t = time.time_ns()
            writer.write("tankguard/panda/command", COMMAND_TYPE, codec.encode(command), t)
            sys.stdout.write(f"{seq} {t}\n")
            sys.stdout.flush()
            seq += 1


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]))
