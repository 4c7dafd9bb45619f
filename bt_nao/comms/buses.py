"""The two Bus implementations and the factory, in one import:
``from bt_nao.comms.buses import LcmBus, LoopbackNetwork, open_bus``."""

from bt_nao.comms.lcm_bus import DEFAULT_LCM_URL, LcmBus, MulticastUnavailable, open_bus, with_recv_buf
from bt_nao.comms.loopback import LoopbackBus, LoopbackNetwork

__all__ = [
    "DEFAULT_LCM_URL",
    "LcmBus",
    "LoopbackBus",
    "LoopbackNetwork",
    "MulticastUnavailable",
    "open_bus",
    "with_recv_buf",
]
