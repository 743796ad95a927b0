"""BundledPublisher over a real zenoh session: bundles of its count, its phase first."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import zenoh

from tankguard.protocol.bundles import unbundle
from tankguard.protocol.codec import decode, encode
from tankguard.protocol.messages import Bundle, TorqueCommand
from tankguard.services.bundled_publisher import BundledPublisher
from tests.support.stack import hub, receive

KEY = "tankguard/panda/command"


@pytest.fixture
def session(endpoint: str) -> Iterator[zenoh.Session]:
    with hub(endpoint) as session:
        yield session


def _command(seq: int) -> TorqueCommand:
    return TorqueCommand(seq=seq, tau_d=np.full(7, float(seq)))


def test_bundles_hold_count_messages_the_first_count_minus_phase(session: zenoh.Session) -> None:
    heard = session.declare_subscriber(KEY, zenoh.handlers.FifoChannel(64))
    publisher = BundledPublisher(session, KEY, TorqueCommand, count=10, phase=4)
    for seq in range(25):  # the message or its bytes: the same bundle
        if seq % 2:
            publisher.put_encoded(encode(_command(seq)))
        else:
            publisher.put(_command(seq))
    publisher.flush()
    publisher.flush()  # nothing waits: nothing is sent
    bundles = [receive(heard, Bundle) for _ in range(3)]
    seqs = [[decode(data, TorqueCommand).seq for _, data in unbundle(b)] for b in bundles]
    assert seqs == [list(range(6)), list(range(6, 16)), list(range(16, 25))]
    times = [t for b in bundles for t, _ in unbundle(b)]
    assert times == sorted(times)
    assert heard.handler.try_recv() is None


@pytest.mark.parametrize(("count", "phase"), [(0, 0), (10, 10), (10, -1)])
def test_a_bundle_that_cannot_be_is_refused(session: zenoh.Session, count: int, phase: int) -> None:
    with pytest.raises(ValueError, match="bundle"):
        BundledPublisher(session, KEY, TorqueCommand, count=count, phase=phase)
