"""Tree status deltas decode back to the same tree as a full snapshot, whatever changed."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from bt_nao.comms.tree_status import STATUS_CODES, NodeInfo, TreeStatusDecoder, TreeStatusEncoder
from bt_nao.msgs.bt_nao_msgs import tree_status_t

STATUSES = sorted(STATUS_CODES)


def infos(n: int) -> list[NodeInfo]:
    """A chain-and-fan tree of ``n`` nodes (node k's parent is k // 2)."""
    return [NodeInfo(k, (k - 1) // 2 if k else -1, f"node{k}", "Sequence" if k % 3 else "Leaf") for k in range(n)]


node_state = st.tuples(st.sampled_from(STATUSES), st.text(max_size=30))


def roundtrip(msg: tree_status_t, sender: str = "nao1") -> tree_status_t:
    """``msg`` as a listener receives it (encoded, decoded), sender filled as the Link would."""
    msg.sender = sender
    return tree_status_t.decode(msg.encode())


def as_state(msg: tree_status_t) -> list[tuple[str, str]]:
    return [(n.status, n.feedback) for n in msg.nodes]


@settings(max_examples=150, deadline=None)
@given(st.integers(1, 40).flatmap(lambda n: st.tuples(st.just(n), st.lists(st.lists(node_state, min_size=n, max_size=n),
                                                                             min_size=2, max_size=6))))
def test_a_delta_decodes_to_the_same_tree_as_a_full_snapshot(case) -> None:
    n, states = case
    tree = infos(n)
    encoder, decoder, reference = TreeStatusEncoder(tree), TreeStatusDecoder(), TreeStatusDecoder()
    first = decoder.apply(roundtrip(encoder.message(states[0], 0)))
    assert first is not None and as_state(first) == states[0]
    for tick, state in enumerate(states[1:], start=1):
        delta = roundtrip(encoder.message(state, tick))
        assert not delta.full and delta.num_nodes == 0
        assert delta.num_changes == sum(a != b for a, b in zip(states[0], state, strict=True))
        got = decoder.apply(delta)
        # the reference: a full snapshot of the same state, from an independent encoder
        want = reference.apply(roundtrip(TreeStatusEncoder(tree).message(state, tick, full=True)))
        assert got is not None and want is not None
        assert [(x.id, x.parent_id, x.name, x.type, x.status, x.feedback) for x in got.nodes] == \
            [(x.id, x.parent_id, x.name, x.type, x.status, x.feedback) for x in want.nodes]
        assert got.tick_count == tick


def test_a_late_listener_waits_for_the_next_full_snapshot_and_a_lost_delta_costs_nothing() -> None:
    tree = infos(5)
    encoder = TreeStatusEncoder(tree)
    a = [("RUNNING", "")] * 5
    b = [("SUCCESS", "done")] + a[1:]
    c = [("SUCCESS", "done"), ("FAILURE", "blocked")] + a[2:]
    early = roundtrip(encoder.message(a, 1))
    lost = roundtrip(encoder.message(b, 2))  # a listener never gets this one
    late = TreeStatusDecoder()
    assert late.apply(lost) is None  # no full snapshot yet: nothing to apply a delta to
    listener = TreeStatusDecoder()
    assert listener.apply(early) is not None
    after = listener.apply(roundtrip(encoder.message(c, 3)))
    assert after is not None and as_state(after) == c  # against the full one, not the lost delta
    full = roundtrip(encoder.message(c, 4, full=True))
    assert full.full and full.snapshot == 2
    assert as_state(late.apply(full)) == c
    # a delta against an older full snapshot than the listener holds is refused, not misapplied
    stale = roundtrip(encoder.message(a, 5))
    stale.snapshot = 1
    assert listener.apply(roundtrip(full)) is not None and listener.apply(stale) is None


def test_a_malformed_delta_is_refused() -> None:
    encoder = TreeStatusEncoder(infos(3))
    listener = TreeStatusDecoder()
    listener.apply(roundtrip(encoder.message([("RUNNING", "")] * 3, 0)))
    bad = roundtrip(encoder.message([("SUCCESS", "")] + [("RUNNING", "")] * 2, 1))
    bad.change_id = [7]  # no such node
    assert listener.apply(bad) is None
    bad.change_id, bad.change_status = [0], [42]  # no such status
    assert listener.apply(bad) is None
