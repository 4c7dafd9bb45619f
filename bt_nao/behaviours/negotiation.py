"""Negotiation leaves (NEGOTIATION ontology): INIT_NEGO, STEP2 tie-breaks, READY.

The rules live in :mod:`bt_nao.behaviours.negotiation_state`; the agent records every
negotiation message it hears into ``ctx.negotiation``. While a leaf waits for its teammates it
re-sends this robot's own messages every ``Tuning.nego_resend`` seconds, so a lost packet only
delays the result; a teammate still silent after ``Tuning.nego_timeout`` seconds is reported by
name (a warning, and the leaf's feedback), and the leaf keeps re-sending.
"""

from __future__ import annotations

import logging
import random

from py_trees.common import Status

from bt_nao.behaviours.base import Condition, Leaf, port

log = logging.getLogger(__name__)


def resend_own(ctx) -> None:
    """Send this robot's negotiation messages again (INIT_NEGO, its STEP2 draws, READY)."""
    nego = ctx.negotiation
    if ctx.name in nego.init:
        ctx.outbox.negotiation("INIT_NEGO", odom=ctx.init_odom, number=ctx.nego_nonce)
    for round_, number in sorted(nego.sent_step2.items()):
        ctx.outbox.negotiation("STEP2", number=number, round_=round_)
    if ctx.name in nego.ready:
        ctx.outbox.negotiation("READY", winner=nego.ready[ctx.name])


class _Await(Leaf, register=False):
    """RUNNING until ``done()``, re-sending our messages while waiting; then SUCCESS."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {}

    def start(self) -> None:
        self.started_at = self.ctx.now()
        self.next_resend = self.started_at + self.ctx.tuning.nego_resend
        self.reported = False

    def done(self) -> bool:
        raise NotImplementedError

    def waiting_for(self) -> list[str]:
        return []

    def act(self) -> Status:
        if self.done():
            return Status.SUCCESS
        now = self.ctx.now()
        if now >= self.next_resend:
            resend_own(self.ctx)
            self.next_resend = now + self.ctx.tuning.nego_resend
        missing = ", ".join(self.waiting_for())
        self.feedback_message = "waiting for " + missing
        waited = now - self.started_at
        if waited >= self.ctx.tuning.nego_timeout:
            self.feedback_message += f" (no answer for {waited:.0f} s)"
            if not self.reported:
                self.reported = True
                log.warning("%s: %s: no answer from %s for %.0f s; still re-sending",
                            self.ctx.name, self.name.rsplit(".", 1)[-1], missing, waited)
        return Status.RUNNING


class SendInitNego(Leaf):
    """Send ``INIT_NEGO X`` with this robot's odometry position (and record it), and a nonce of
    this life (drawn from the name and the time, so a restarted robot's differs). SUCCESS."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        odom = self.ctx.body.odometry()
        self.ctx.init_odom = odom
        self.ctx.nego_nonce = random.Random(f"{self.ctx.name}:{self.ctx.now()!r}").getrandbits(62)
        self.ctx.negotiation.receive_init(self.ctx.name, odom.x, odom.y, odom.theta)
        self.ctx.outbox.negotiation("INIT_NEGO", odom=odom, number=self.ctx.nego_nonce)
        return Status.SUCCESS


class AwaitInitNegos(_Await):
    """RUNNING until an INIT_NEGO from every teammate is in; then SUCCESS."""

    def done(self) -> bool:
        return self.ctx.negotiation.has_all_init()

    def waiting_for(self) -> list[str]:
        return [n for n in self.ctx.negotiation.team if n not in self.ctx.negotiation.init]


class IsWinnerDecided(Condition):
    """SUCCESS with ``winner`` when the messages so far single out one robot (smallest distance
    to its own origin, then the highest STEP2 draw); FAILURE while robots are still tied."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {"winner": port(str, "name of the robot whose start pose is the map origin")}

    def act(self) -> Status:
        winner = self.ctx.negotiation.winner()
        if winner is None:
            round_, names = self.ctx.negotiation.contenders()
            return self.fail(f"tie in round {round_}: {', '.join(names)}")
        self.ctx.winner = winner
        self.out("winner", winner)
        self.feedback_message = winner
        return Status.SUCCESS


class SendStep2(Leaf):
    """If this robot is tied in the current round, draw a random number and send ``STEP2 NUM``
    (robots not tied send nothing). SUCCESS with the ``round`` being decided."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {"round": port(int, "the tie-break round now being drawn (1, 2, ...)")}

    def act(self) -> Status:
        self.out("round", max(1, self.ctx.negotiation.contenders()[0]))
        round_ = self.ctx.negotiation.pending_draw()
        if round_ is not None:
            number = self.ctx.rng.randrange(1 << 31)
            self.ctx.negotiation.record_own_draw(round_, number)
            self.ctx.outbox.negotiation("STEP2", number=number, round_=round_)
            self.feedback_message = f"round {round_}: {number}"
        return Status.SUCCESS


class AwaitStep2(_Await):
    """RUNNING until every robot tied in ``round`` has sent its STEP2 for it; then SUCCESS."""

    INPUT_PORTS = {"round": port(int, "the tie-break round (from SendStep2)")}

    def done(self) -> bool:
        return not self.ctx.negotiation.waiting_for_draws(self.inp("round"))

    def waiting_for(self) -> list[str]:
        return self.ctx.negotiation.waiting_for_draws(self.inp("round"))


class SendReady(Leaf):
    """Send ``READY`` (naming the winner as this robot sees it). SUCCESS."""

    INPUT_PORTS = {"winner": port(str, "the negotiated winner")}
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        winner = self.inp("winner")
        self.ctx.negotiation.receive_ready(self.ctx.name, winner)
        self.ctx.outbox.negotiation("READY", winner=winner)
        return Status.SUCCESS


class AwaitReady(_Await):
    """RUNNING until a READY from every teammate is in; SUCCESS then (FAILURE if a teammate
    names another winner, which the rules make impossible unless a peer is broken)."""

    def done(self) -> bool:
        return self.ctx.negotiation.all_ready()

    def waiting_for(self) -> list[str]:
        return [n for n in self.ctx.negotiation.team if n not in self.ctx.negotiation.ready]

    def act(self) -> Status:
        status = super().act()
        if status is Status.SUCCESS and self.ctx.negotiation.disagreements():
            return self.fail("teammates disagree on the winner: " + ", ".join(self.ctx.negotiation.disagreements()))
        return status
