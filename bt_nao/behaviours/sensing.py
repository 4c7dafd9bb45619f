"""Sensing leaves: fresh sonar readings and the questions asked of them (what the sonars say,
side by side and by vote: ``echoes``)."""

from __future__ import annotations

from py_trees.common import Status

from bt_nao.behaviours.base import Condition, Leaf, port


class ReadSonar(Leaf):
    """Wait until every reading that votes (``Tuning.sonar_votes``, ``EchoVote``) was taken
    after this leaf started (plus ``Tuning.sonar_settle``), so a reading from before a turn is
    never used. RUNNING until then; SUCCESS with the nearest ``d_left``/``d_right`` (inf =
    nothing in range, 0 = presence below the minimum range)."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {
        "d_left": port(float, "nearest left echo (m)"),
        "d_right": port(float, "nearest right echo (m)"),
    }

    def start(self) -> None:
        self.after = self.ctx.now() + self.ctx.tuning.sonar_settle

    def act(self) -> Status:
        left, right = self.ctx.echoes()
        if self.ctx.echo_vote.since() < self.after:
            return Status.RUNNING
        self.out("d_left", left)
        self.out("d_right", right)
        return Status.SUCCESS


class IsPathBlocked(Condition):
    """SUCCESS when ``blocked`` is true (the last walk was stopped by an obstacle), else FAILURE."""

    INPUT_PORTS = {"blocked": port(bool, "written by WalkDiscover")}
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        return Status.SUCCESS if self.inp("blocked") else Status.FAILURE


class IsSurroundingKnown(Condition):
    """SUCCESS when the policy sees nothing left to learn around the robot (the survey can be
    skipped; the seed policy never skips), else FAILURE."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        return Status.SUCCESS if self.ctx.policy.skip_survey(self.ctx) else Status.FAILURE
