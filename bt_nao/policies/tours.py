"""Survey tours: the turn before each look of a survey, for the policies' ``survey_plan``."""

from __future__ import annotations

import itertools
import math

from bt_nao.geometry import sense_against


def quarter_tour(sense: float, quarter: float = math.pi / 2) -> list[float]:
    """The source's survey: four ``quarter`` turns in one ``sense`` (+1 counter-clockwise), a
    look after each (left, behind, right, ahead when counter-clockwise), 360 degrees in all, so
    the robot ends facing where it began and going straight on needs no turn."""
    return [sense * quarter] * 4


def full_tour(turned: float, quarter: float = math.pi / 2) -> list[float]:
    """Turns before each of four looks: ahead, one side, the other side, behind (the frontier
    policy's survey: 360 degrees of turning, ending facing backwards), the sense chosen against
    ``turned`` (the sum of all turns so far, ``RobotContext.turned``) so that a turn-scale error
    of the odometry stays bounded instead of growing per survey."""
    sense = sense_against(turned)
    return [0.0, -sense * quarter, sense * 2 * quarter, sense * quarter]


def shortest_tour(headings: list[float], turned: float = 0.0) -> list[float]:
    """Turns (each in [-pi, pi]) that face every relative heading in ``headings`` once, from
    heading 0, with the least turning in all; ties go to the order that brings ``turned`` plus
    the tour's sum closest to zero."""
    if not headings:
        return []
    best: tuple[float, float, list[float]] | None = None
    for order in itertools.permutations(headings):
        at, turns = 0.0, []
        for h in order:
            t = math.remainder(h - at, 2 * math.pi)
            if abs(abs(t) - math.pi) < 1e-9:  # half a turn either way: turn against the sum
                t = sense_against(turned + sum(turns)) * math.pi
            turns.append(t)
            at = h
        key = (round(sum(abs(t) for t in turns), 9), round(abs(turned + sum(turns)), 9))
        if best is None or key < best[:2]:
            best = (*key, turns)
    return best[2]
