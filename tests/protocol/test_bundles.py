"""Bundles carry many messages of one key as one, bytes and times unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from tankguard.protocol.bundles import BundleError, bundle, unbundle
from tankguard.protocol.codec import decode, encode, typename_of
from tankguard.protocol.messages import Bundle, SimGroundTruth


def _truth(seq: int) -> bytes:
    tau = np.full(7, 0.5 * seq)
    return encode(SimGroundTruth(seq, seq * 1000, tau, np.zeros(3), seq % 3))


def test_a_bundle_over_cdr_gives_back_each_message_and_its_time() -> None:
    payloads = [_truth(seq) for seq in range(10)]
    times = [1_700_000_000_000_000_000 + seq for seq in range(10)]
    wire = encode(bundle(typename_of(SimGroundTruth), times, payloads))
    message = decode(wire, Bundle)
    assert message.type_name == "tankguard_msgs/msg/SimGroundTruth"
    back = list(unbundle(message))
    assert [t for t, _ in back] == times
    assert [bytes(data) for _, data in back] == payloads
    assert decode(bytes(back[7][1]), SimGroundTruth).seq == 7


def test_disagreeing_lists_are_named_before_any_message() -> None:
    good = bundle("tankguard_msgs/msg/SimGroundTruth", [1, 2], [_truth(1), _truth(2)])
    short = Bundle(good.type_name, good.log_times, good.sizes, good.payloads[:-1])
    with pytest.raises(BundleError, match="the sizes add up to"):
        next(unbundle(short))
    untimed = Bundle(good.type_name, good.log_times[:1], good.sizes, good.payloads)
    with pytest.raises(BundleError, match="1 log times for 2 messages"):
        next(unbundle(untimed))


def test_a_bundle_needs_a_time_for_each_payload() -> None:
    with pytest.raises(ValueError, match="1 log times for 2 payloads"):
        bundle("tankguard_msgs/msg/SimGroundTruth", [1], [_truth(1), _truth(2)])
