"""With a team key: tampered, replayed and unsigned messages are dropped and counted."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from bt_nao.comms import channels, signing
from bt_nao.comms.buses import LoopbackNetwork
from bt_nao.comms.link import Link
from bt_nao.errors import InputError
from bt_nao.msgs.bt_nao_msgs import chat_t

KEY = b"team-key-0123456789abcdef"


def _chat(text: str) -> chat_t:
    msg = chat_t()
    msg.recipient, msg.text = "all", text
    return msg


@pytest.fixture
def team(clock):
    net = LoopbackNetwork(clock=clock)
    tap: list[tuple[str, bytes]] = []
    raw = net.endpoint("raw")
    raw.subscribe(".*", lambda c, d: tap.append((c, d)))
    a = Link(net.endpoint("a"), "a", key=KEY, clock=clock)
    b = Link(net.endpoint("b"), "b", key=KEY, clock=clock)
    got: list[str] = []
    b.subscribe("BTNAO_.*", chat_t, lambda c, m: got.append(m.text))
    return net, raw, tap, a, b, got


def test_signed_messages_pass(team):
    _, raw, tap, a, b, got = team
    a.send(channels.CHAT, _chat("hello"))
    b.handle()
    raw.handle()
    assert got == ["hello"]
    assert signing.is_envelope(tap[0][1])


def test_tampered_unsigned_wrong_key_and_moved_messages_are_rejected(team):
    net, raw, tap, a, b, got = team
    a.send(channels.CHAT, _chat("hello"))
    raw.handle()
    sealed = tap[0][1]
    tampered = bytearray(sealed)
    tampered[-40] ^= 0x01  # a payload byte
    raw.publish(channels.CHAT, bytes(tampered))
    plain = _chat("unsigned")
    plain.sender = "a"
    raw.publish(channels.CHAT, plain.encode())
    stranger = Link(net.endpoint("s"), "s", key=b"another-key-0123456789")
    stranger.send(channels.CHAT, _chat("stranger"))
    raw.publish(channels.CONTROL, sealed)  # a valid tag copied to another channel
    b.handle()
    assert got == ["hello"]
    assert b.stats[channels.CHAT].rejected == 3
    assert b.stats[channels.CONTROL].rejected == 1


def test_replays_are_rejected_but_reordering_within_the_window_is_not(team):
    _, raw, tap, a, b, got = team
    for text in ("one", "two", "three"):
        a.send(channels.CHAT, _chat(text))
    raw.handle()
    envelopes = [d for _, d in tap]
    b.handle()
    assert got == ["one", "two", "three"]
    for data in envelopes:  # replay them all
        raw.publish(channels.CHAT, data)
    b.handle()
    assert got == ["one", "two", "three"]
    assert b.stats[channels.CHAT].rejected == 3


def test_unkeyed_link_accepts_plain_and_signed(clock):
    net = LoopbackNetwork(clock=clock)
    a = Link(net.endpoint("a"), "a", key=KEY, clock=clock)
    plain = Link(net.endpoint("p"), "p", clock=clock)
    b = Link(net.endpoint("b"), "b", clock=clock)
    got = []
    b.subscribe(channels.CHAT, chat_t, lambda c, m: got.append(m.text))
    a.send(channels.CHAT, _chat("signed"))
    plain.send(channels.CHAT, _chat("plain"))
    b.handle()
    assert got == ["signed", "plain"]


@given(st.lists(st.integers(0, 400), max_size=200), st.integers(1, 64))
def test_replay_window_accepts_each_number_at_most_once(seqs, window):
    w = signing.ReplayWindow(window)
    accepted = [s for s in seqs if w.accept("x", s)]
    assert len(accepted) == len(set(accepted))
    # the newest number ever seen is always accepted the first time
    if seqs:
        assert max(seqs) in accepted


@given(st.permutations(list(range(1, 33))))
def test_replay_window_accepts_any_reordering_inside_it(seqs):
    w = signing.ReplayWindow(64)
    assert all(w.accept("x", s) for s in seqs)


def test_load_key(tmp_path):
    assert signing.load_key(None, env={}) is None
    assert signing.load_key(None, env={signing.KEY_ENV: "k" * 20}) == b"k" * 20
    f = tmp_path / "team.key"
    f.write_text("s" * 32 + "\n")
    assert signing.load_key(f) == b"s" * 32
    f.write_text("short")
    with pytest.raises(InputError, match="team.key.*at least 16"):
        signing.load_key(f)
    with pytest.raises(InputError, match="cannot read"):
        signing.load_key(tmp_path / "missing.key")
