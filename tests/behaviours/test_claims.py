"""Target claims: one per robot, lapsing at their expiry, released on demand."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from bt_nao.behaviours.claims import ClaimBook


def test_claims_lapse_after_expiry() -> None:
    book = ClaimBook("nao1")
    book.receive("nao2", (3, 4), expiry=10.0, utility=1.0)
    assert book.taken_by_others(9.9) == {(3, 4)}
    assert book.taken_by_others(10.0) == set()  # a silent robot's claim stops steering us
    assert "nao2" not in book.claims  # and is forgotten


def test_new_claim_replaces_old_and_release_removes_it() -> None:
    book = ClaimBook("nao1")
    book.receive("nao2", (1, 1), 50.0, 1.0)
    book.receive("nao2", (2, 2), 50.0, 1.0)
    assert book.taken_by_others(0.0) == {(2, 2)}
    book.receive("nao2", (1, 1), 50.0, 1.0, release=True)  # releasing another cell: no effect
    assert book.taken_by_others(0.0) == {(2, 2)}
    book.receive("nao2", (2, 2), 50.0, 1.0, release=True)
    assert book.taken_by_others(0.0) == set()


def test_own_claim_is_not_taken_and_higher_utility_wins() -> None:
    book = ClaimBook("nao1")
    book.receive("nao1", (0, 0), 50.0, 5.0)
    book.receive("nao2", (1, 0), 50.0, 2.0)
    book.receive("nao3", (2, 0), 50.0, 2.0)
    assert book.taken_by_others(0.0) == {(1, 0), (2, 0)}
    # I value (1, 0) more than nao2 does; a tie with nao3 goes to the smaller name (nao1)
    assert book.taken_by_others(0.0, {(1, 0): 3.0, (2, 0): 2.0}) == set()
    assert book.taken_by_others(0.0, {(1, 0): 1.0}) == {(1, 0), (2, 0)}
    assert book.mine(0.0).target == (0, 0)


@given(st.lists(st.tuples(st.sampled_from(["nao2", "nao3", "nao4"]), st.integers(-5, 5), st.floats(0, 100)),
                max_size=20), st.floats(0, 100))
def test_only_unexpired_claims_count(claims, now) -> None:
    book = ClaimBook("nao1")
    latest = {}
    for sender, cell, expiry in claims:
        book.receive(sender, (cell, 0), expiry, 1.0)
        latest[sender] = ((cell, 0), expiry)
    expected = {target for target, expiry in latest.values() if expiry > now}
    assert book.taken_by_others(now) == expected
