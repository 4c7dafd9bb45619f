"""The loopback network: own echoes, seeded faults, delays in the given clock, partitions."""

from __future__ import annotations

import pytest

from bt_nao.comms.buses import LoopbackNetwork, open_bus


def _collect(bus):
    got: list[tuple[str, bytes]] = []
    bus.subscribe(".*", lambda c, d: got.append((c, d)))
    return got


def _run(seed: int, clock) -> list[bytes]:
    net = LoopbackNetwork(seed=seed, loss=0.3, duplicate=0.2, reorder=0.3, delay=0.01, clock=clock)
    a, b = net.endpoint("a"), net.endpoint("b")
    got = _collect(b)
    for i in range(200):
        a.publish("CH", i.to_bytes(2, "big"))
        clock.advance(0.005)
        b.handle()
    clock.advance(1.0)
    b.handle()
    return [d for _, d in got]


def test_every_endpoint_hears_itself_even_with_total_loss(clock):
    net = LoopbackNetwork(loss=1.0, clock=clock)
    a, b = net.endpoint("a"), net.endpoint("b")
    got_a, got_b = _collect(a), _collect(b)
    a.publish("X", b"1")
    assert a.handle() == 1 and b.handle() == 0
    assert got_a == [("X", b"1")] and got_b == []


def test_faults_are_deterministic_for_a_seed_and_differ_between_seeds(clock):
    from copy import copy

    first = _run(7, copy(clock))
    assert first == _run(7, copy(clock))
    assert first != _run(8, copy(clock))


def test_fault_rates_and_kinds(clock):
    received = _run(3, clock)
    values = [int.from_bytes(d, "big") for d in received]
    unique = set(values)
    assert 0.6 * 200 < len(unique) < 0.8 * 200  # ~30% loss
    assert len(values) > len(unique)  # duplicates arrived
    assert values != sorted(values)  # reordered


def test_delay_is_in_the_clock_time(clock):
    net = LoopbackNetwork(delay=0.5, clock=clock)
    a, b = net.endpoint("a"), net.endpoint("b")
    got = _collect(b)
    a.publish("X", b"1")
    assert b.handle() == 0
    clock.advance(0.49)
    assert b.handle() == 0
    clock.advance(0.02)
    assert b.handle() == 1 and got == [("X", b"1")]


def test_partition_and_heal(clock):
    net = LoopbackNetwork(clock=clock)
    buses = {n: net.endpoint(n) for n in "abc"}
    got = {n: _collect(b) for n, b in buses.items()}
    net.partition([["a", "b"], ["c"]])
    buses["a"].publish("X", b"p")
    buses["c"].publish("X", b"q")
    for b in buses.values():
        b.handle()
    assert got["b"] == [("X", b"p")] and got["c"] == [("X", b"q")]
    assert net.stats.partitioned == 3
    net.heal()
    buses["c"].publish("X", b"r")
    for b in buses.values():
        b.handle()
    assert got["a"][-1] == ("X", b"r") and got["b"][-1] == ("X", b"r")


def test_patterns_match_whole_channel_names(clock):
    net = LoopbackNetwork(clock=clock)
    a = net.endpoint("a")
    got = []
    a.subscribe("BTNAO_POSE_.*", lambda c, d: got.append(c))
    for ch in ("BTNAO_POSE_nao1", "BTNAO_MAP", "XBTNAO_POSE_nao1"):
        a.publish(ch, b"")
    a.handle()
    assert got == ["BTNAO_POSE_nao1"]


def test_messages_published_by_handlers_wait_for_the_next_handle(clock):
    net = LoopbackNetwork(clock=clock)
    a = net.endpoint("a")
    a.subscribe("X", lambda c, d: a.publish("X", d))  # an echo loop
    a.publish("X", b"1")
    assert a.handle() == 1
    assert a.handle() == 1


def test_bad_parameters_and_bus_names():
    with pytest.raises(ValueError, match="loss"):
        LoopbackNetwork(loss=1.5)
    with pytest.raises(ValueError, match="bus 'carrier-pigeon'"):
        open_bus("carrier-pigeon")
    with pytest.raises(ValueError, match="two groups"):
        LoopbackNetwork().partition([["a"], ["a"]])
