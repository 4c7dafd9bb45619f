"""The negotiation rule book on its own: winners, ties, STEP2 rounds, arrival order."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bt_nao.behaviours.negotiation_state import Negotiation


def team(n: int) -> list[str]:
    return [f"nao{i + 1}" for i in range(n)]


def test_single_robot_wins_alone() -> None:
    nego = Negotiation("nao1", ["nao1"])
    assert nego.winner() is None  # nothing received yet, not even its own INIT_NEGO
    nego.receive_init("nao1", 0.0, 0.0)
    assert nego.winner() == "nao1"
    assert nego.pending_draw() is None


def test_smallest_distance_to_own_origin_wins() -> None:
    nego = Negotiation("nao1", team(3))
    nego.receive_init("nao1", 0.3, 0.4)  # 0.5
    nego.receive_init("nao2", 0.1, 0.0)  # 0.1
    assert nego.winner() is None  # nao3 missing
    nego.receive_init("nao3", -0.2, 0.0)  # 0.2
    assert nego.winner() == "nao2"


def test_tie_goes_to_step2_and_highest_number_wins() -> None:
    nego = Negotiation("nao1", team(3))
    for name in team(3):
        nego.receive_init(name, 0.0, 0.0) if name != "nao3" else nego.receive_init(name, 1.0, 0.0)
    assert nego.contenders() == (1, ["nao1", "nao2"])
    assert nego.pending_draw() == 1
    nego.record_own_draw(1, 10)
    assert nego.pending_draw() is None
    assert nego.waiting_for_draws() == ["nao2"]
    nego.receive_step2("nao3", 1, 999)  # not tied: its draw does not count
    nego.receive_step2("nao2", 1, 11)
    assert nego.winner() == "nao2"


def test_repeated_ties_repeat_the_draw_among_those_tied() -> None:
    names = team(4)
    nego = Negotiation("nao4", names)
    for name in names:
        nego.receive_init(name, 0.0, 0.0)
    for name in names:
        nego.receive_step2(name, 1, 7 if name != "nao1" else 3)  # three tied at 7
    assert nego.contenders() == (2, ["nao2", "nao3", "nao4"])
    assert nego.pending_draw() == 2
    for name in ("nao2", "nao3", "nao4"):
        nego.receive_step2(name, 2, 5)  # all tied again
    assert nego.contenders() == (3, ["nao2", "nao3", "nao4"])
    nego.receive_step2("nao2", 3, 1)
    nego.receive_step2("nao3", 3, 2)
    nego.receive_step2("nao4", 3, 2)
    assert nego.contenders() == (4, ["nao3", "nao4"])
    nego.receive_step2("nao3", 4, 9)
    nego.receive_step2("nao4", 4, 8)
    assert nego.winner() == "nao3"


def test_duplicates_and_strangers_are_told_apart() -> None:
    nego = Negotiation("nao1", team(2))
    assert nego.receive_init("nao2", 1.0, 0.0)
    assert not nego.receive_init("nao2", 5.0, 0.0)  # a duplicate keeps the first value
    assert nego.init["nao2"] == pytest.approx(1.0)
    assert not nego.receive_init("intruder", 0.0, 0.0)
    assert not nego.receive_init("nao1", math.nan, 0.0)
    assert nego.ignored == 2
    assert nego.receive_ready("nao2", "nao2")
    assert not nego.receive_ready("nao2", "nao2")


def test_team_must_contain_me_and_be_unique() -> None:
    with pytest.raises(ValueError):
        Negotiation("nao9", team(2))
    with pytest.raises(ValueError):
        Negotiation("nao1", ["nao1", "nao1"])


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 8),
    data=st.data(),
)
def test_every_robot_agrees_whatever_the_arrival_order(n: int, data: st.DataObject) -> None:
    names = team(n)
    distances = data.draw(st.lists(st.sampled_from([0.0, 0.5, 1.0]), min_size=n, max_size=n))
    # the draws of every round, small numbers so that ties happen often
    draws = {r: data.draw(st.lists(st.integers(0, 2), min_size=n, max_size=n)) for r in range(1, 40)}
    draws[39] = list(range(n))  # the last round always decides
    books = {name: Negotiation(name, names) for name in names}
    messages = [("init", s, distances[k]) for k, s in enumerate(names)]
    order = data.draw(st.permutations(messages))
    for book in books.values():
        for _, sender, dist in order:
            book.receive_init(sender, dist, 0.0)
    # everyone draws when asked, and everyone hears every draw (in a shuffled order)
    for _ in range(40):
        pending = [(name, book.pending_draw()) for name, book in books.items() if book.pending_draw()]
        if not pending:
            break
        sent = [(name, r, draws[r][names.index(name)]) for name, r in pending]
        for name, r, number in sent:
            books[name].record_own_draw(r, number)
        for book in books.values():
            for name, r, number in data.draw(st.permutations(sent)):
                book.receive_step2(name, r, number)
    winners = {book.winner() for book in books.values()}
    assert len(winners) == 1 and None not in winners
    winner = winners.pop()
    assert distances[names.index(winner)] == min(distances)
