"""Lifecycle leaves: the start order and the end of the exploration."""

from __future__ import annotations

from py_trees.common import Status

from bt_nao.behaviours.base import Condition, Leaf


class HasStartOrder(Condition):
    """SUCCESS once a ``start`` control order has arrived (the agent records it), else FAILURE."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        return Status.SUCCESS if self.ctx.start_ordered else Status.FAILURE


class DeclareFinished(Leaf):
    """Stop the body, give up any claim and record that this robot has finished. SUCCESS."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        if not self.ctx.finished:
            self.ctx.body.stop()
            if self.ctx.policy is not None:
                self.ctx.policy.release(self.ctx)
            self.ctx.finished = True
        self.feedback_message = "nothing reachable is left to explore"
        return Status.SUCCESS
