"""The ASCII view of a live tree status, from a real agent's snapshot."""

from __future__ import annotations

from bt_helpers import Team, world

from bt_nao.tools.tree_views import render_status


def test_render_status_indents_children_under_their_parents() -> None:
    team = Team(world("tiny"))
    team.order()
    agent = team.agents[0]
    assert team.run_until(lambda: agent.state == "Survey", 60.0)
    msg = agent.snapshot()
    msg.sender = agent.name
    text = render_status(msg)
    lines = text.splitlines()
    assert lines[0].startswith("nao1  tick ")
    assert lines[1].startswith("  [*] Explore (Sequence)")  # the root, running
    assert len(lines) == 1 + msg.num_nodes
    survey = next(k for k, line in enumerate(lines) if "] Survey.Survey (Selector)" in line)
    cycle = next(k for k, line in enumerate(lines) if "] Cycle (Sequence)" in line)
    indent = len(lines[survey]) - len(lines[survey].lstrip())
    assert indent == len(lines[cycle]) - len(lines[cycle].lstrip()) + 2
    assert "[*]" in lines[survey]


def test_tree_watch_prints_a_live_status_heard_over_udp_multicast(capsys) -> None:
    import random
    import threading
    import time

    from bt_nao.comms import channels
    from bt_nao.comms.lcm_bus import LcmBus
    from bt_nao.comms.link import Link
    from bt_nao.tools.cli import main

    team = Team(world("tiny"))
    team.order()
    agent = team.agents[0]
    team.run_until(lambda: agent.state == "Survey", 60.0)
    url = f"udpm://239.255.76.67:{random.randint(20000, 40000)}?ttl=0"
    publisher = Link(LcmBus(url), "nao1")
    stop = threading.Event()

    def publish() -> None:
        while not stop.is_set():
            publisher.send(channels.tree_channel("nao1"), agent.snapshot())
            time.sleep(0.05)

    thread = threading.Thread(target=publish, daemon=True)
    thread.start()
    try:
        assert main(["tree", "watch", "--lcm-url", url, "--robot", "nao1", "--once", "--duration", "5"]) == 0
    finally:
        stop.set()
        thread.join()
        publisher.close()
    out = capsys.readouterr().out
    assert out.startswith("nao1  tick ")
    assert "[*] Explore (Sequence)" in out and "Survey.Survey" in out
