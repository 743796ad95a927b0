"""The lease book-keeping alone: one holder, refusals by name, ends by release or token."""

from __future__ import annotations

import pytest

from tankguard.services.errors import NoLeaseTokenError, NotOwnerError, RobotClaimedError
from tankguard.services.ownership import LeaseEvent, Ownership


def test_one_holder_at_a_time_and_only_its_secret_is_owned() -> None:
    ownership = Ownership()
    ownership.token_appeared("a")
    ownership.token_appeared("b")
    lease = ownership.claim("a")
    assert ownership.holder == "a"
    assert ownership.owns(lease.secret)
    assert not ownership.owns(None)
    assert not ownership.owns(bytes(len(lease.secret)))
    with pytest.raises(RobotClaimedError, match="held by 'a'"):
        ownership.claim("b")
    assert ownership.take_events() == [LeaseEvent(lease, ended=False)]
    assert not ownership.pending


def test_a_claim_without_a_token_is_refused() -> None:
    ownership = Ownership()
    with pytest.raises(NoLeaseTokenError, match="'ghost'"):
        ownership.claim("ghost")
    assert ownership.holder is None


def test_release_needs_the_secret_and_ends_the_lease_cleanly() -> None:
    ownership = Ownership()
    ownership.token_appeared("a")
    lease = ownership.claim("a")
    with pytest.raises(NotOwnerError, match="held by 'a'"):
        ownership.release(b"not the lease")
    assert ownership.release(lease.secret) == lease
    assert ownership.holder is None
    assert not ownership.owns(lease.secret)
    assert ownership.take_events()[-1] == LeaseEvent(lease, ended=True, lost=False)


def test_the_holders_token_ending_ends_the_lease_as_lost_and_frees_the_robot() -> None:
    ownership = Ownership()
    ownership.token_appeared("a")
    ownership.token_appeared("b")
    ownership.token_appeared("c")
    lease = ownership.claim("a")
    assert not ownership.token_vanished("c"), "another token's end is not the lease's"
    assert ownership.token_vanished("a")
    assert ownership.pending
    assert ownership.take_events() == [
        LeaseEvent(lease, ended=False),
        LeaseEvent(lease, ended=True, lost=True),
    ]
    assert ownership.claim("b").holder == "b"
    assert ownership.token_vanished("b")
    with pytest.raises(NoLeaseTokenError):
        ownership.claim("a")  # its token is gone: a lease could never end with it
