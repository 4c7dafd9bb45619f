"""The real LCM bus: two OS processes over UDP multicast (ttl=0, a port of its own)."""

from __future__ import annotations

import logging
import subprocess
import sys
import time

import pytest

from bt_nao.comms import channels
from bt_nao.comms.buses import (
    DEFAULT_LCM_URL,
    LcmBus,
    LoopbackBus,
    MulticastUnavailable,
    open_bus,
    with_recv_buf,
)
from bt_nao.comms.link import Link
from bt_nao.msgs.bt_nao_msgs import chat_t, map_update_t

UNOPENABLE = "udpm://300.1.1.1:7667?ttl=0"  # not an address: fails before anything is sent


def test_recv_buf_size_is_always_in_the_url():
    assert with_recv_buf(DEFAULT_LCM_URL) == DEFAULT_LCM_URL + "&recv_buf_size=2097152"
    assert with_recv_buf("udpm://239.255.76.67:7667?ttl=0&recv_buf_size=5") == "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=5"
    assert with_recv_buf("udpm://239.255.76.67:7667") == "udpm://239.255.76.67:7667?recv_buf_size=2097152"


def test_unopenable_multicast_says_how_to_fix_it_or_falls_back(caplog):
    with pytest.raises(MulticastUnavailable, match=r"ip route add 224\.0\.0\.0/4 dev lo"):
        open_bus("lcm", UNOPENABLE)
    with caplog.at_level(logging.WARNING):
        bus = open_bus("lcm", UNOPENABLE, allow_fallback=True, agent="nao1")
    assert isinstance(bus, LoopbackBus) and bus.name == "nao1"
    assert "falling back" in caplog.text
    bus.close()


def test_an_lcm_bus_hears_itself(lcm_url):
    bus = LcmBus(lcm_url)
    got = []
    bus.subscribe("SELF", lambda c, d: got.append(d))
    bus.publish("SELF", b"ping")
    deadline = time.monotonic() + 2
    while not got and time.monotonic() < deadline:
        bus.handle(0.1)
    assert got == [b"ping"]
    bus.close()


def test_two_processes_exchange_messages_over_udp_multicast(lcm_url, publisher):
    link = Link(LcmBus(lcm_url), "listener")
    got: list[map_update_t] = []
    link.subscribe(channels.MAP, map_update_t, lambda c, m: got.append(m))
    proc = publisher(lcm_url, 30, 50.0)
    deadline = time.monotonic() + 10
    while len(got) < 30 and time.monotonic() < deadline:
        link.handle(0.05)
    out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0 and out.strip() == "30"
    assert len(got) == 30  # we subscribed before the other process started: nothing to lose on lo
    seqs = [m.seq for m in got]
    assert seqs == sorted(seqs) and all(m.sender == "pub" for m in got)
    assert link.stats[channels.MAP].undecodable == 0
    link.close()


def test_a_second_process_receives_what_we_send(lcm_url):
    code = (
        "import sys\nfrom bt_nao.comms.buses import LcmBus\nfrom bt_nao.comms.link import Link\n"
        "from bt_nao.msgs.bt_nao_msgs import chat_t\n"
        "link = Link(LcmBus(sys.argv[1]), 'child'); got = []\n"
        "link.subscribe('BTNAO_CHAT', chat_t, lambda c, m: got.append(m.text))\n"
        "print('ready', flush=True)\n"
        "import time; t = time.monotonic()\n"
        "while 'bye' not in got and time.monotonic() - t < 10: link.handle(0.05)\n"
        "print(','.join(got), flush=True)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code, lcm_url], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        link = Link(LcmBus(lcm_url), "parent")
        for text in ("a", "b", "bye"):
            msg = chat_t()
            msg.recipient, msg.text = "child", text
            link.send(channels.CHAT, msg)
            time.sleep(0.02)
        out, _ = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert out.strip() == "a,b,bye"
