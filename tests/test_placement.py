"""The placement disc (Params.r_init_rule, placement_radius): the thesis's 5 and 10 robots start
within r_init as given, a larger group on a disc that grows to keep the thesis's 10-robot cover,
and a placement too crowded to succeed at random is refused before any compute."""

import dataclasses
import math

import numpy as np
import pytest

from swarmjax.reference import numpy_sim
from swarmjax.runs.design import SweepConfig
from swarmjax.runs.records import params_from_json
from swarmjax.sim.params import THESIS_LARGEST_GROUP, THESIS_PLACEMENT_COVER, Params
from swarmjax.sim.setup import MAX_PLACEMENT_COVER, Setup

P = Params()
FIXED = dataclasses.replace(P, r_init_rule="fixed")


def cover(n, radius, p=P):
  """The robots' area over the disc's free annulus (outside r_nest + r_sbot)."""
  return n * p.r_sbot**2 / (radius**2 - (p.r_nest + p.r_sbot)**2)


def test_the_thesis_sizes_keep_r_init_as_given():
  assert P.r_init_rule == "scaled" and P.r_init == 0.5
  for n in range(1, THESIS_LARGEST_GROUP + 1):
    assert P.placement_radius(n) == FIXED.placement_radius(n) == P.r_init  # bit for bit
  assert cover(THESIS_LARGEST_GROUP, 0.5) == pytest.approx(THESIS_PLACEMENT_COVER, rel=1e-12)


def test_a_larger_group_keeps_the_thesis_cover_and_never_shrinks_r_init():
  for n in (11, 20, 50, 80, 200, 1000):
    radius = P.placement_radius(n)
    assert radius > P.r_init
    assert cover(n, radius) == pytest.approx(THESIS_PLACEMENT_COVER, rel=1e-12)
    assert FIXED.placement_radius(n) == P.r_init
    wide = dataclasses.replace(P, r_init=5.0)  # a disc wider than the rule's is kept
    assert wide.placement_radius(n) == 5.0
  assert P.placement_radius(80) == pytest.approx(1.3326, abs=1e-4)
  assert P.placement_radius(200) == pytest.approx(2.0955, abs=1e-4)


def test_80_robots_fit_under_the_scaled_rule_and_are_refused_on_the_fixed_disc():
  Setup(80, "moving").check(P)
  Setup(1000, "moving").check(P)
  with pytest.raises(ValueError, match=r"80 robots of radius 0.059 m do not fit at random within "
                     r"r_init=0.5 m of the nest \(cover 128% > 35%\); raise r_init or set "
                     r"r_init_rule='scaled'"):
    Setup(80, "moving").check(FIXED)
  # The largest group the fixed 0.5 m disc takes, as before the rule.
  most = max(n for n in range(1, 100) if cover(n, 0.5) <= MAX_PLACEMENT_COVER)
  assert most == 21
  Setup(most, "moving").check(FIXED)
  with pytest.raises(ValueError, match="do not fit"):
    Setup(most + 1, "moving").check(FIXED)


def test_the_scaled_rule_leaves_a_small_disc_of_the_thesis_sizes_to_be_refused():
  # The rule widens only discs of more than 10 robots (of any size: the cover is of their own
  # radius), so a crowded disc of 10 is refused with its numbers, and 11 get the rule's disc.
  small = dataclasses.replace(P, r_init=0.2)
  with pytest.raises(ValueError, match=r"^10 robots of radius 0.059 m do not fit at random within "
                     r"r_init=0.2 m of the nest \(cover 437% > 35%\); raise r_init$"):
    Setup(10, "moving").check(small)
  Setup(11, "moving").check(small)
  assert small.placement_radius(11) == P.placement_radius(11)
  big = dataclasses.replace(P, r_sbot=0.118)
  assert cover(40, big.placement_radius(40), big) == pytest.approx(THESIS_PLACEMENT_COVER)
  Setup(40, "moving").check(big)


def test_an_unknown_rule_is_refused():
  with pytest.raises(ValueError, match="r_init_rule must be one of fixed, scaled"):
    Params(r_init_rule="grows")


def test_records_without_the_rule_read_as_the_disc_they_ran_on():
  # Groups above 10 ran on the fixed disc; up to 10 both rules place alike, and the record reads
  # with today's default so that it compares equal to today's config.
  recorded = dataclasses.asdict(P)
  del recorded["r_init_rule"]
  assert params_from_json(recorded, (5, 20)).r_init_rule == "fixed"
  assert params_from_json(recorded, (5, 10)) == params_from_json(recorded) == P
  for robots, rule in (((5, 10), "scaled"), ((5, 15), "fixed")):
    config = SweepConfig(strategies=("moving",), robots=robots, seeds=(0,), steps=1,
                         grid=(0.01,), experiments=("chain_formation",)).to_json()
    del config["params"]["r_init_rule"]
    assert SweepConfig.from_json(config).params.r_init_rule == rule
  assert params_from_json(dataclasses.asdict(FIXED), (5,)) == FIXED


def test_the_reference_places_a_large_group_on_the_scaled_disc():
  pose = numpy_sim.random_pose(np.random.default_rng(0), Setup(80, "moving"), P)
  distance = np.linalg.norm(pose[:, :2], axis=1)
  assert distance.max() <= P.placement_radius(80) and distance.max() > P.r_init
  assert distance.min() > P.r_nest + P.r_sbot
  gaps = [math.dist(a, b) for i, a in enumerate(pose[:, :2]) for b in pose[i + 1:, :2]]
  assert min(gaps) > 2 * P.r_sbot
