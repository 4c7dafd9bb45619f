"""Robot bodies: the one small interface behaviours use, and the real-robot implementations.

The simulated NAO lives in ``dart_sim.body``; a real NAO is ``bt_nao.bodies.naoqi`` (libqi,
imported only when used); the NAO's size and sonars are ``bt_nao.bodies.nao_spec``.
"""

from bt_nao.bodies.base import BACK_TO_BACK_GAP, Body, BodySpec, SonarReading, SonarSpec

__all__ = ["BACK_TO_BACK_GAP", "Body", "BodySpec", "SonarReading", "SonarSpec"]
