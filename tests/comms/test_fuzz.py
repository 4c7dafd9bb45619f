"""Fuzzing every decoder and loader (bt_nao.tools.fuzz) with hypothesis: mutated and random
bytes as LCM packets of every type (through a real robot agent's, a control agent's and a keyed
link's receive path), room files, map YAML/PGM pairs, tree XML and event logs. Every input is
accepted or rejected the documented way (a counted bus rejection, an InputError): never a crash
and never a hang (a case takes well under a second). The 100,000-case run is bench/fuzz_bench.py."""

from __future__ import annotations

import functools
import logging
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bt_nao.tools.fuzz import TARGET_NAMES, mutate, targets


@functools.cache
def _targets(tmp: str) -> dict:
    return {t.name: t for t in targets(tmp)}


@pytest.fixture(scope="module")
def by_name(tmp_path_factory) -> dict:
    return _targets(str(tmp_path_factory.mktemp("fuzz")))


@pytest.fixture(autouse=True)
def _quiet():
    """Every bad packet logs a (rate-limited) warning: keep them out of the output, and put the
    level back for the other tests."""
    logger = logging.getLogger("bt_nao")
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    yield
    logger.setLevel(level)


def test_an_unknown_xml_encoding_is_an_input_error(by_name):
    """Found by the fuzz bench: ``encoding="UTF-x"`` raised LookupError from the XML parser."""
    tree = by_name["tree"]
    assert not tree.run(tree.seeds[0].replace(b'encoding="UTF-8"', b'encoding="UTF-x"', 1))


def test_every_seed_input_is_accepted(by_name):
    """The mutations start from valid inputs: the fuzz explores around the real formats."""
    for target in by_name.values():
        if target.name in ("packet:pose2d_t", "packet:map_tile_t", "packet:tree_node_t"):
            assert not target.run(target.seeds[0])  # nested types: never a message on their own
        else:
            assert target.run(target.seeds[0]), target.name


@pytest.mark.parametrize("name", TARGET_NAMES)
@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(rng=st.randoms(use_true_random=False), raw=st.binary(max_size=300), use_raw=st.booleans())
def test_no_input_crashes_or_hangs(by_name, name, rng, raw, use_raw):
    target = by_name[name]
    data = raw if use_raw else mutate(rng, rng.choice(target.seeds))
    start = time.monotonic()
    assert target.run(data) in (True, False)  # anything raised fails the test (a crash)
    assert time.monotonic() - start < 5.0  # ~5 ms a case; a hang would take for ever
