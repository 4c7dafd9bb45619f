"""Link: fills sender/seq/utime, skips own echoes, and never lets a peer's packet raise."""

from __future__ import annotations

import logging

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bt_nao.comms import channels
from bt_nao.comms.buses import LoopbackNetwork
from bt_nao.comms.link import Link
from bt_nao.msgs.bt_nao_msgs import chat_t, map_update_t, robot_pose_t


@pytest.fixture
def pair(clock):
    net = LoopbackNetwork(clock=clock)
    return net, Link(net.endpoint("a"), "a", clock=clock), Link(net.endpoint("b"), "b", clock=clock)


def _chat(text: str = "hi") -> chat_t:
    msg = chat_t()
    msg.recipient, msg.text = "all", text
    return msg


def test_send_fills_sender_seq_utime_and_counts(pair, clock):
    _, a, b = pair
    got = []
    b.subscribe(channels.CHAT, chat_t, lambda c, m: got.append(m))
    clock.advance(2.5)
    n1 = a.send(channels.CHAT, _chat("one"))
    n2 = a.send(channels.CHAT, _chat("two"))
    b.handle()
    assert [(m.sender, m.seq, m.utime, m.text) for m in got] == [("a", 1, 2_500_000, "one"), ("a", 2, 2_500_000, "two")]
    assert n1 == len(_filled("one")) and a.stats[channels.CHAT].sent == 2
    assert a.stats[channels.CHAT].sent_bytes == n1 + n2
    assert b.stats[channels.CHAT].messages == 2 and b.stats[channels.CHAT].bytes == n1 + n2


def _filled(text: str) -> bytes:
    msg = _chat(text)
    msg.sender, msg.seq, msg.utime = "a", 1, 2_500_000
    return msg.encode()


def test_own_echoes_are_skipped_unless_asked_for(pair):
    _, a, _ = pair
    skipped, included = [], []
    a.subscribe(channels.CHAT, chat_t, lambda c, m: skipped.append(m))
    a.subscribe(channels.CHAT, chat_t, lambda c, m: included.append(m), include_own=True)
    a.send(channels.CHAT, _chat())
    a.handle()
    assert skipped == [] and len(included) == 1
    assert a.stats[channels.CHAT].own == 1


def test_seq_counts_per_channel(pair):
    _, a, b = pair
    got = []
    b.subscribe("BTNAO_.*", chat_t, lambda c, m: got.append((c, m.seq)))
    for ch in (channels.CHAT, channels.CONTROL, channels.CHAT):
        a.send(ch, _chat())
    b.handle()
    assert got == [(channels.CHAT, 1), (channels.CONTROL, 1), (channels.CHAT, 2)]


def test_corrupt_truncated_and_foreign_packets_are_counted_not_raised(pair, caplog):
    net, _, b = pair
    raw = net.endpoint("raw")
    got = []
    b.subscribe(channels.CHAT, chat_t, lambda c, m: got.append(m))
    good = _filled("hello")
    pose = robot_pose_t().encode()
    for data in (good[:-3], good + b"extra", b"", b"\x01" * 5, pose, good[:8] + b"\xff" * 40):
        raw.publish(channels.CHAT, data)
    raw.publish(channels.CHAT, good)
    with caplog.at_level(logging.WARNING):
        b.handle()
    assert [m.text for m in got] == ["hello"]
    assert b.stats[channels.CHAT].undecodable == 6
    # rate-limited: one warning for the burst, not six
    assert sum("undecodable" in r.message for r in caplog.records) == 1


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=300), st.integers(0, 200))
def test_any_mutilated_packet_is_either_delivered_or_counted(noise, cut):
    net = LoopbackNetwork()
    raw, b = net.endpoint("raw"), Link(net.endpoint("b"), "b")
    got = []
    b.subscribe(channels.MAP, map_update_t, lambda c, m: got.append(m))
    data = map_update_t().encode()[:cut] + noise
    raw.publish(channels.MAP, data)
    b.handle()
    stats = b.stats[channels.MAP]
    assert len(got) + stats.undecodable == 1


def test_handler_exceptions_are_caught_and_counted(pair):
    _, a, b = pair

    def boom(channel, msg):
        raise RuntimeError("leaf bug")

    b.subscribe(channels.CHAT, chat_t, boom)
    a.send(channels.CHAT, _chat())
    assert b.handle() == 1
    assert b.stats[channels.CHAT].dropped == 1


def test_channel_names_are_checked(pair):
    _, a, _ = pair
    with pytest.raises(ValueError, match="63"):
        a.send("X" * 64, _chat())
    with pytest.raises(ValueError, match="robot name"):
        channels.pose_channel("bad name")
    assert channels.pose_channel("nao1") == "BTNAO_POSE_nao1"
    assert channels.robot_of("BTNAO_TREE_nao2") == "nao2" and channels.robot_of(channels.MAP) is None


def test_totals_and_close(pair):
    _, a, b = pair
    b.subscribe(channels.CHAT, chat_t, lambda c, m: None)
    a.send(channels.CHAT, _chat())
    a.send(channels.CONTROL, _chat())
    b.handle()
    assert a.totals()["sent"] == 2 and b.totals()["messages"] == 1
    b.close()
    a.send(channels.CHAT, _chat())  # a closed peer is simply gone
    assert b.bus.closed
