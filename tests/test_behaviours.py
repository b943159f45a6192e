"""Behaviour vectors against the thesis's equations on hand-made geometry; the wheel map."""

import numpy as np
import pytest
from scenes import NEST, knob, objects, robot

from swarmjax.sim.behaviours import behaviour, choose_member, wheel_speeds
from swarmjax.sim.codes import Colour, State
from swarmjax.sim.controller import neighbours
from swarmjax.sim.model import STRATEGY_TERMS
from swarmjax.sim.params import Params

P = Params()
B, G, R, X = Colour.BLUE, Colour.GREEN, Colour.RED, Colour.EXPLORER
FE, BE = State.FORWARD_EXPLORER, State.BACKWARD_EXPLORER
CL, CNL = State.CHAIN_LAST, State.CHAIN_NOT_LAST
QUIET = np.zeros(P.n_proximity, np.float32)


def e(a):
  return np.array([np.cos(a), np.sin(a)])


def f_ad(d, a, target):  # eq. 3.1 with the sign its text describes (behaviours module doc)
  return (d - target) / P.d_camera * e(a)


def f_mp(a):  # eq. 3.2
  return np.array([-np.sin(a), np.cos(a)])


def choose(seen, forward):  # the explorer's pick among the members it perceives
  return choose_member(neighbours(Colour.NONE, seen).member, seen, forward)


def force(ctrl, seen, activation=QUIET, strategy="aligning", **model):
  return np.asarray(behaviour(ctrl, seen, activation, knob(strategy=strategy, **model), P))


def test_adjust_distance_attracts_when_far_repels_when_near():
  far = force(robot(FE), objects((1, B, 0.40, 0.3)))
  near = force(robot(FE), objects((1, B, 0.05, 0.3)))
  assert far @ e(0.3) > 0 and near @ e(0.3) < 0


def test_explorer_vector_eq_3_4():
  seen = objects((1, B, 0.3, 0.7))
  want = P.g_ad * f_ad(0.3, 0.7, P.d_expl) + P.g_mp * f_mp(0.7)
  np.testing.assert_allclose(force(robot(FE), seen), want, atol=1e-6)


def test_move_perpendicular_circles_clockwise():
  # Member on the robot's right: going straight ahead orbits it clockwise.
  np.testing.assert_allclose(f_mp(-np.pi / 2), [1, 0], atol=1e-12)
  np.testing.assert_allclose(force(robot(FE), objects((1, B, P.d_expl, -np.pi / 2))), [1, 0],
                             atol=1e-6)


def test_explorer_without_members_only_avoids_collisions():
  activation = QUIET.copy()
  activation[0] = 0.5
  np.testing.assert_allclose(force(robot(FE), objects((2, X, 0.3, 1.0)), activation), [-0.5, 0],
                             atol=1e-6)


def test_avoid_collisions_eq_3_3():
  activation = QUIET.copy()
  activation[0], activation[4] = 0.5, 0.25  # ahead, and to the left (90 degrees)
  seen = objects((1, B, P.d_expl, -np.pi / 2))
  np.testing.assert_allclose(force(robot(FE), seen, activation), [1 - 0.5, -0.25], atol=1e-6)


@pytest.mark.parametrize("a, b, forward_pick, backward_pick", [
    ((NEST, Colour.NEST), (1, B), 1, NEST),
    ((NEST, Colour.NEST), (1, G), 1, NEST),
    ((1, B), (2, G), 2, 1),
    ((1, G), (2, R), 2, 1),
    ((1, R), (2, B), 2, 1),
    ((2, G), (1, B), 2, 1),
])
def test_explorer_chooses_member_by_sequence(a, b, forward_pick, backward_pick):
  seen = objects((a[0], a[1], 0.2, 0.0), (b[0], b[1], 0.3, 1.0))
  assert choose(seen, True)[0] == forward_pick
  assert choose(seen, False)[0] == backward_pick


def test_explorer_same_colours_takes_the_closer():
  seen = objects((1, G, 0.35, 0.0), (2, G, 0.25, 1.0), (3, B, 0.45, 2.0))
  assert choose(seen, True)[0] == 2 and choose(seen, False)[0] == 2


def test_aligning_member_eqs_3_5_to_3_9():
  member = robot(CNL, colour=B, positioned=True)
  seen = objects((NEST, Colour.NEST, 0.35, np.pi), (1, G, 0.42, 0.2), (2, B, 0.3, 1.0))
  want = (P.g_ad * f_ad(0.35, np.pi, P.d_chain) + P.g_al * (e(np.pi) + e(0.2))
          + P.g_me * (P.d_camera - 0.3) / P.d_camera * e(1.0))
  np.testing.assert_allclose(force(member, seen), want, atol=1e-6)


def test_member_uses_closest_previous_and_next():
  member = robot(CNL, colour=G, positioned=True)
  seen = objects((1, B, 0.45, 0.0), (2, B, 0.38, 0.5), (3, R, 0.44, 2.0), (4, R, 0.41, 3.0))
  want = P.g_ad * f_ad(0.38, 0.5, P.d_chain) + P.g_al * (e(0.5) + e(3.0))
  np.testing.assert_allclose(force(member, seen), want, atol=1e-6)


def test_align_next_beyond_skips_a_next_colour_beside_the_previous():
  # The nest behind (pi); a red robot 65 degrees from it (bearing 2.0), the closer one, and
  # another at 0.3, on the far side. "closest" aligns with the first, "beyond" with the second.
  member = robot(CNL, colour=G, positioned=True)
  seen = objects((1, B, 0.38, np.pi), (3, R, 0.30, 2.0), (4, R, 0.44, 0.3))
  ad = P.g_ad * f_ad(0.38, np.pi, P.d_chain)
  np.testing.assert_allclose(force(member, seen), ad + P.g_al * (e(np.pi) + e(2.0)), atol=1e-6)
  np.testing.assert_allclose(force(member, seen, align_next="beyond"),
                             ad + P.g_al * (e(np.pi) + e(0.3)), atol=1e-6)
  only_beside = objects((1, B, 0.38, np.pi), (3, R, 0.30, 2.0))
  np.testing.assert_allclose(force(member, only_beside, align_next="beyond"), ad, atol=1e-6)


def test_head_align_never_leaves_the_first_member_to_adjust_distance_alone():
  # A blue first member: the nest behind, its green next member ahead and to the left. With
  # "with_nest" it aligns between the two; with "never" only the nest's distance acts. A green
  # member (previous: a blue robot) aligns under both readings.
  head = robot(CNL, colour=B, positioned=True)
  seen = objects((NEST, Colour.NEST, 0.35, np.pi), (1, G, 0.42, 0.6))
  ad = P.g_ad * f_ad(0.35, np.pi, P.d_chain)
  np.testing.assert_allclose(force(head, seen), ad + P.g_al * (e(np.pi) + e(0.6)), atol=1e-6)
  np.testing.assert_allclose(force(head, seen, head_align="never"), ad, atol=1e-6)
  second = robot(CNL, colour=G, positioned=True)
  seen = objects((1, B, 0.38, np.pi), (3, R, 0.44, 0.3))
  np.testing.assert_allclose(force(second, seen, head_align="never"),
                             P.g_ad * f_ad(0.38, np.pi, P.d_chain) + P.g_al * (e(np.pi) + e(0.3)),
                             atol=1e-6)


def test_moving_last_member_adds_perpendicular_only_without_explorers():
  last = robot(CL, colour=G, positioned=True)
  alone = objects((1, B, 0.42, 0.3))
  base = P.g_ad * f_ad(0.42, 0.3, P.d_chain)
  np.testing.assert_allclose(force(last, alone, strategy="moving"),
                             base + P.g_mp_last * f_mp(0.3), atol=1e-6)
  np.testing.assert_allclose(force(last, alone, strategy="aligning"), base, atol=1e-6)
  with_explorer = objects((1, B, 0.42, 0.3), (2, X, 0.6, 2.0))
  np.testing.assert_allclose(force(last, with_explorer, strategy="moving"), base, atol=1e-6)


def test_static_member_and_member_without_previous_stand_still():
  member = robot(CL, colour=G, positioned=True)
  np.testing.assert_allclose(force(member, objects((1, B, 0.3, 0.3)), strategy="static"), 0)
  np.testing.assert_allclose(force(member, objects((2, R, 0.3, 0.3))), 0)


@pytest.mark.parametrize("motion", ["away", "circling"])
def test_a_joiner_moves_the_same_in_every_strategy(motion):
  # A joiner's motion does not depend on the strategy: under "away" straight out to d_chain.
  joiner = robot(CL, colour=G, positioned=False)
  seen = objects((1, B, 0.2, 1.0))
  want = force(joiner, seen, joiner_motion=motion)
  if motion == "away":
    np.testing.assert_allclose(want, P.g_ad * f_ad(0.2, 1.0, P.d_chain), atol=1e-6)
  for strategy in ("static", "aligning", "moving"):
    np.testing.assert_allclose(force(joiner, seen, strategy=strategy, joiner_motion=motion), want,
                               atol=1e-6)


def test_joiner_motion_circling_adds_the_explorers_perpendicular():
  # Under "circling" a joiner keeps the explorer's move perpendicular (clockwise round the member
  # it joined) beside adjust distance to d_chain; under "away" it only moves out.
  joiner = robot(CL, colour=G, positioned=False)
  seen = objects((1, B, 0.2, 1.0))
  away = P.g_ad * f_ad(0.2, 1.0, P.d_chain)
  np.testing.assert_allclose(force(joiner, seen, joiner_motion="away"), away, atol=1e-6)
  np.testing.assert_allclose(force(joiner, seen, joiner_motion="circling"),
                             away + P.g_mp * np.array([-np.sin(1.0), np.cos(1.0)]), atol=1e-6)
  lit = robot(CL, colour=G, positioned=True)  # a positioned member is not a joiner
  np.testing.assert_allclose(force(lit, seen, joiner_motion="circling"), force(lit, seen),
                             atol=1e-6)


def test_lost_chain_eq_3_12_and_lost_robots_stand_still():
  seen = objects((1, X, 0.3, 0.5), (2, X, 0.05, -2.0))
  want = P.g_ad * (f_ad(0.3, 0.5, P.d_lost) + f_ad(0.05, -2.0, P.d_lost))
  np.testing.assert_allclose(force(robot(State.LOST_CHAIN), seen), want, atol=1e-6)
  np.testing.assert_allclose(force(robot(State.LOST_ROBOTS), seen), 0)


@pytest.mark.parametrize("alpha, want", [
    (0.3, (np.cos(0.6), 1.0)),
    (2.0, (np.cos(4.0 - np.pi), -1.0)),
    (3.5, (-1.0, -np.cos(7.0))),
    (5.0, (1.0, -np.cos(10.0 - np.pi))),
])
def test_wheel_map_quadrants(alpha, want):
  np.testing.assert_allclose(wheel_speeds(0.5 * e(alpha)), 0.5 * np.array(want), atol=1e-6)
  np.testing.assert_allclose(wheel_speeds(3.0 * e(alpha)), np.array(want), atol=1e-6)


def test_wheel_map_straight_and_zero():
  np.testing.assert_allclose(wheel_speeds(np.array([2.0, 0.0])), [1, 1], atol=1e-6)
  np.testing.assert_allclose(wheel_speeds(np.array([-0.4, 0.0])), [-0.4, -0.4], atol=1e-6)
  np.testing.assert_allclose(wheel_speeds(np.zeros(2)), [0, 0], atol=1e-12)


def test_a_strategy_is_one_row_of_terms(monkeypatch):
  """A toy strategy registered as a row: a tail that only circles its previous member."""
  monkeypatch.setitem(STRATEGY_TERMS, "circling",
                      dict(adjust=0.0, avoid=0.0, align=0.0, merge=0.0, lead=1.0))
  last = robot(CL, colour=G, positioned=True)
  seen = objects((1, B, 0.42, 0.3), (2, G, 0.3, 1.0))
  np.testing.assert_allclose(force(last, seen, strategy="circling"), P.g_mp_last * f_mp(0.3),
                             atol=1e-6)
