"""map_update_t <-> MapUpdate round trips exactly; text forms are the source's."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from bt_nao.comms.codec import msg_to_update, text_of, update_to_msg
from bt_nao.comms.types import decode_strict
from bt_nao.geometry import Pose2D
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.msgs.bt_nao_msgs import chat_t, map_update_t, negotiation_t, target_claim_t

finite = st.floats(-1e4, 1e4, allow_nan=False)
poses = st.builds(Pose2D, finite, finite, st.floats(-math.pi, math.pi))
distances = st.one_of(st.just(math.inf), st.floats(0, 10))
sizes = st.floats(0.01, 2.0)
updates = st.builds(
    MapUpdate,
    kind=st.sampled_from(list(UpdateKind)),
    pose=poses,
    pose_from=st.one_of(st.none(), poses),
    d_left=distances,
    d_right=distances,
    width=sizes,
    length=sizes,
    reach=sizes,
)


@given(updates)
def test_update_round_trips_through_the_wire(update):
    wire = update_to_msg(update).encode()
    back = msg_to_update(decode_strict(map_update_t, wire))
    assert back == update
    assert back.text() == update.text()


def test_unknown_kind_is_a_value_error():
    msg = map_update_t()
    msg.kind = 42
    with pytest.raises(ValueError, match="unknown kind 42"):
        msg_to_update(msg)


def test_text_forms_are_the_sources():
    upd = MapUpdate(UpdateKind.OBSTACLE, Pose2D(1, 0, 0), Pose2D(0, 0, 0), d_left=0.5, d_right=math.inf)
    msg = update_to_msg(upd)
    msg.sender = "nao1"
    assert text_of("BTNAO_MAP", msg) == "nao1: OBS from (0.00,0.00,0) to (1.00,0.00,0) dist 0.50 to inf"
    assert text_of("BTNAO_MAP", update_to_msg(MapUpdate(UpdateKind.FREE_POSITION, Pose2D(1, 2, 0)))) == (
        "FREE position (1.00,2.00,0)"
    )
    nego = negotiation_t()
    nego.step, nego.odom_pose.x = negotiation_t.INIT_NEGO, 0.25
    assert text_of("BTNAO_NEGO", nego) == "INIT_NEGO (0.25,0.00,0)"
    nego.step, nego.number = negotiation_t.STEP2, 1234
    assert text_of("BTNAO_NEGO", nego) == "STEP2 1234"
    nego.step = negotiation_t.READY
    assert text_of("BTNAO_NEGO", nego) == "READY"
    chat = chat_t()
    chat.sender, chat.recipient, chat.text = "control", "all", "start"
    assert text_of("BTNAO_CHAT", chat) == "control: to all: start"
    claim = target_claim_t()
    claim.ci, claim.cj, claim.utility = 3, -2, 1.5
    assert text_of("BTNAO_CLAIM", claim) == "CLAIM (3,-2) utility 1.50"
