"""Each transition rule of docs/model.md (section 5) on hand-made, noise-free perceptions of one
robot."""

import numpy as np
import pytest
from scenes import NEST, PREY, knob, member, objects, robot

from swarmjax.sim.codes import Colour, State
from swarmjax.sim.controller import TABLE_ROWS, fail, led_colour, lit, transition
from swarmjax.sim.params import Params

P = Params()
B, G, R, X = Colour.BLUE, Colour.GREEN, Colour.RED, Colour.EXPLORER
FE, BE = State.FORWARD_EXPLORER, State.BACKWARD_EXPLORER
CL, CNL = State.CHAIN_LAST, State.CHAIN_NOT_LAST
LC, LR = State.LOST_CHAIN, State.LOST_ROBOTS


def step(ctrl, seen, u=0.5, p_ec=0.1, p_ce=0.1, **model):
  new, _ = transition(ctrl, seen, np.float32(u), knob(p_ec, p_ce, **model), np.int32(7), P)
  return new


def test_table_has_every_state_as_source():
  sources = {m for row in TABLE_ROWS for m in row[0]}
  assert len(sources) == 7  # six states, CHAIN_LAST split by `positioned`


# Condition 1: exactly one chain-member and u < P_expl->chain.
def test_cond1_join_the_nest_becomes_blue_unlit():
  new = step(robot(FE), objects((NEST, Colour.NEST, 0.3, 0.0)), u=0.05, p_ec=0.1)
  assert new.state == CL and new.colour == B and not new.positioned
  assert new.anchor == NEST and new.join_step == 7


@pytest.mark.parametrize("seen_colour, joined_colour", [(B, G), (G, R), (R, B)])
def test_cond1_colour_sequence_of_a_joining_robot(seen_colour, joined_colour):
  new = step(robot(FE), objects((2, seen_colour, 0.3, 1.0), (3, X, 0.2, 2.0)), u=0.0)
  assert new.state == CL and new.colour == joined_colour and new.anchor == 2


def test_cond1_needs_the_draw():
  assert step(robot(FE), objects((NEST, Colour.NEST, 0.3, 0.0)), u=0.2, p_ec=0.1).state == FE


@pytest.mark.parametrize("explorers, u, joins_crowding", [(0, 0.09, True), (0, 0.11, False),
                                                           (2, 0.27, True), (2, 0.28, False)])
def test_cond1_crowding_adaptation_joins_more_readily_among_explorers(explorers, u,
                                                                      joins_crowding):
  # One chain-member (the nest) and `explorers` robots with their LEDs off in view, P 0.1:
  # under "crowding" the probability is 1 - 0.9^(1 + m) (0.1 alone, 0.271 with two).
  seen = objects((NEST, Colour.NEST, 0.3, 0.0), *[(k, X, 0.2, k) for k in range(explorers)])
  crowding = step(robot(FE), seen, u=u, p_ec=0.1, join_adaptation="crowding")
  fixed = step(robot(FE), seen, u=u, p_ec=0.1)
  assert (crowding.state == CL) == joins_crowding
  assert (fixed.state == CL) == (u < 0.1)


def test_cond1_not_with_two_members():
  seen = objects((NEST, Colour.NEST, 0.3, 0.0), (1, B, 0.3, 2.0))
  assert step(robot(FE), seen, u=0.0).state == FE


def test_join_count_robots_joins_the_one_lit_robot_beside_the_nest():
  beside_nest = objects((NEST, Colour.NEST, 0.3, 0.0), (1, B, 0.3, 2.0))
  new = step(robot(FE), beside_nest, u=0.0, join_count="robots")
  assert new.state == CL and new.colour == G and new.anchor == 1
  two_lit = objects((NEST, Colour.NEST, 0.3, 0.0), (1, B, 0.3, 2.0), (2, B, 0.4, -2.0))
  assert step(robot(FE), two_lit, u=0.0, join_count="robots").state == FE
  nest_alone = objects((NEST, Colour.NEST, 0.3, 0.0), (2, X, 0.2, 1.0))
  new = step(robot(FE), nest_alone, u=0.0, join_count="robots")
  assert new.state == CL and new.colour == B and new.anchor == NEST


def test_join_count_robots_keeps_a_nest_joiner_that_sees_one_lit_member():
  seen = objects((NEST, Colour.NEST, 0.2, 0.0), (1, B, 0.3, 2.0))
  assert step(joining(B), seen).state == FE
  kept = step(joining(B), seen, join_count="robots")
  assert kept.state == CL and not kept.positioned
  crowded = objects((NEST, Colour.NEST, 0.2, 0.0), (1, B, 0.3, 2.0), (2, G, 0.4, -2.0))
  assert step(joining(B), crowded, join_count="robots").state == FE


def test_cond1_not_for_backward_explorers():
  assert step(robot(BE), objects((1, B, 0.3, 0.0)), u=0.0).state == BE


# Joining phase (CHAIN_LAST, not positioned).
def joining(colour=G):
  return robot(CL, colour=colour, positioned=False)


def test_joining_waits_until_d_chain_then_lights():
  still = step(joining(), objects((1, B, P.d_chain - 0.05, 0.0)))
  assert still.state == CL and not still.positioned
  lit = step(joining(), objects((1, B, P.d_chain + 0.01, 0.0)))
  assert lit.state == CL and lit.positioned and lit.colour == G


def test_joining_gives_up_with_two_members_by_default():
  seen = objects((1, B, 0.3, 0.0), (2, R, 0.3, 2.0))
  assert step(joining(), seen).state == FE


def test_joining_gives_up_when_previous_member_lost():
  new = step(joining(), objects((2, X, 0.3, 0.0)))
  assert new.state == FE and not new.positioned


# Condition 2: P_chain->expl and only the previous colour perceived.
def test_cond2_tail_leaves():
  new = step(member(B), objects((NEST, Colour.NEST, 0.4, 0.0)), u=0.05, p_ce=0.1)
  assert new.state == BE and not new.positioned


@pytest.mark.parametrize("extra", [(2, X, 0.3, 1.0), (2, G, 0.4, 3.0),
                                   (PREY, Colour.PREY, 0.4, 2.0)])
def test_cond2_blocked_by_an_explorer_the_next_colour_or_the_prey(extra):
  new = step(member(B), objects((NEST, Colour.NEST, 0.4, 0.0), extra), u=0.0, p_ce=1.0)
  assert new.state in (CL, CNL)


def test_cond2_needs_the_draw():
  assert step(member(G), objects((1, B, 0.4, 0.0)), u=0.5, p_ce=0.1).state == CL


# Condition 3: merging, the clockwise member leaves.
@pytest.mark.parametrize("bearing, leaves", [(-0.5, True), (0.5, False)])
def test_cond3_merge_clockwise_member_leaves(bearing, leaves):
  gap = P.d_merge - 0.01
  seen = objects((NEST, Colour.NEST, 0.4, 0.0), (2, B, P.r_sbot + gap, bearing))
  new = step(member(B), seen, u=0.9, p_ce=0.001)
  assert (new.state == BE) == leaves


def test_cond3_not_beyond_d_merge():
  seen = objects((NEST, Colour.NEST, 0.4, 0.0), (2, B, P.r_sbot + P.d_merge + 0.01, -0.5))
  assert step(member(B), seen, u=0.9).state == CL


def test_merge_distance_perceived_never_merges_members_that_touch():
  # Touching (body gap 0): the camera returns the other's rim at r_sbot = 5.9 cm, over d_merge.
  seen = objects((NEST, Colour.NEST, 0.4, 0.0), (2, B, P.r_sbot, -0.5))
  assert step(member(B), seen, u=0.9, p_ce=0.001).state == BE
  assert step(member(B), seen, u=0.9, p_ce=0.001, merge_distance="perceived").state == CL
  nearer = objects((NEST, Colour.NEST, 0.4, 0.0), (2, B, P.d_merge - 0.01, -0.5))
  assert step(member(B), nearer, u=0.9, p_ce=0.001, merge_distance="perceived").state == BE


# Conditions 4, 5, 6.
def test_cond5_explorer_without_members_is_lost_chain():
  new = step(robot(FE), objects((2, X, 0.3, 0.0)))
  assert new.state == LC and new.saved == FE


def test_cond6_explorer_alone_is_lost_robots():
  new = step(robot(BE), objects((PREY, Colour.PREY, 0.3, 0.0)))
  assert new.state == LR and new.saved == BE


@pytest.mark.parametrize("saved", [FE, BE])
def test_cond4_lost_robot_resumes_its_explorer_state(saved):
  new = step(robot(LC, saved=saved), objects((1, G, 0.3, 0.0)))
  assert new.state == saved


def test_lost_robots_switch_between_lost_states():
  assert step(robot(LR), objects((2, X, 0.3, 0.0))).state == LC
  assert step(robot(LC), objects()).state == LR


def test_chain_members_never_get_lost():
  assert step(member(G), objects()).state == CL
  assert step(member(G, CNL), objects((2, X, 0.2, 0.0))).state == CL


# Conditions 7, 8, 9.
def test_cond7_cond8_last_or_not_last():
  assert step(member(B), objects((NEST, Colour.NEST, 0.4, 0.0), (2, G, 0.4, 3.0))).state == CNL
  assert step(member(B, CNL), objects((NEST, Colour.NEST, 0.4, 0.0))).state == CL
  # Red's next colour is blue.
  assert step(member(R), objects((1, G, 0.4, 0.0), (2, B, 0.4, 3.0))).state == CNL


def test_cond9_backward_explorer_turns_forward_at_the_nest():
  assert step(robot(BE), objects((NEST, Colour.NEST, 0.3, 0.0))).state == FE
  assert step(robot(BE), objects((1, B, 0.3, 0.0))).state == BE


def test_later_blue_member_takes_red_as_previous():
  # A blue member after a red one (no nest in view) is positioned relative to the red.
  assert step(joining(B), objects((2, R, P.d_chain + 0.01, 0.0))).positioned


# The model's open readings (config.Model), each on the scene that tells its choices apart.
LEAVE = dict(u=0.0, p_ce=1.0)


@pytest.mark.parametrize("rule, leaves", [("only_previous", False), ("nothing_else", True),
                                          ("tail_no_explorer", True)])
def test_leave_rule_a_member_that_perceives_nothing(rule, leaves):
  assert (step(member(G), objects(), leave_rule=rule, **LEAVE).state == BE) == leaves


@pytest.mark.parametrize("extra, tail_rule_leaves", [
    ((2, G, 0.4, 2.0), True),  # a member of another chain, same colour
    ((NEST, Colour.NEST, 0.4, 2.0), True),  # the nest, seen by a green member
    ((2, X, 0.3, 1.0), False),  # an explorer relies on it
    ((2, R, 0.4, 3.0), False),  # the next colour: not a tail
    ((PREY, Colour.PREY, 0.4, 2.0), False),  # the prey holds the path
])
def test_leave_rule_what_blocks_leaving(extra, tail_rule_leaves):
  seen = objects((1, B, 0.4, 0.0), extra)
  for rule in ("only_previous", "nothing_else"):
    assert step(member(G), seen, leave_rule=rule, **LEAVE).state != BE
  left = step(member(G), seen, leave_rule="tail_no_explorer", **LEAVE).state == BE
  assert left == tail_rule_leaves


# Model.leave_neighbourhood: an explorer circling the tail (0.15 m, d_expl), one passing at 0.3 m
# and one near the camera's range (0.48 m); which hold a green tail in place under each reading.
@pytest.mark.parametrize("neighbourhood, held_at", [
    ("camera", (0.15, 0.3, 0.48)), ("d_chain", (0.15, 0.3)), ("proximity", (0.15,))])
def test_leave_neighbourhood_how_near_an_explorer_holds_a_tail(neighbourhood, held_at):
  for dist in (0.15, 0.3, 0.48):
    seen = objects((1, B, 0.4, 0.0), (2, X, dist, 1.0))
    left = step(member(G), seen, leave_rule="tail_no_explorer",
                leave_neighbourhood=neighbourhood, **LEAVE).state == BE
    assert left == (dist not in held_at), (neighbourhood, dist)


@pytest.mark.parametrize("rule", ["only_previous", "nothing_else", "tail_no_explorer"])
def test_leave_rule_every_reading_lets_a_lone_tail_leave(rule):
  assert step(member(G), objects((1, B, 0.4, 0.0)), leave_rule=rule, **LEAVE).state == BE


@pytest.mark.parametrize("rule, gives_up", [("crowded_or_lost", True), ("lost", False)])
def test_joiner_give_up_with_two_members_in_view(rule, gives_up):
  seen = objects((1, B, 0.3, 0.0), (2, R, 0.3, 2.0))
  assert (step(joining(), seen, joiner_give_up=rule).state == FE) == gives_up


@pytest.mark.parametrize("rule", ["crowded_or_lost", "lost"])
def test_joiner_give_up_every_reading_gives_up_without_its_previous_member(rule):
  assert step(joining(), objects((2, X, 0.3, 0.0)), joiner_give_up=rule).state == FE


def test_member_alone_lost_turns_its_leds_off_and_comes_back_backward():
  lost = step(member(G, CNL), objects(), member_alone="lost")
  assert lost.state == LR and not lost.positioned and lost.saved == BE
  assert step(lost, objects((1, B, 0.3, 0.0)), member_alone="lost").state == BE


def test_member_alone_lost_only_when_nothing_is_in_view():
  for seen in (objects((2, X, 0.2, 0.0)), objects((NEST, Colour.NEST, 0.4, 0.0))):
    assert step(member(G), seen, member_alone="lost").state in (CL, CNL)


def test_a_robot_that_fails_keeps_its_registers_its_leds_go_out_and_it_stays_failed():
  lone_tail = objects((1, B, 0.4, 0.0))
  ctrl = member(G)
  k = knob(failure_rate=0.5)  # 0.05 a control step
  new, row = transition(ctrl, lone_tail, np.float32(0.0), knob(p_ce=1.0), np.int32(7), P)
  assert new.state == BE and row >= 0  # it would leave its chain...
  failed, row = fail(ctrl, new, row, np.float32(0.04), k, P)  # ...but fails first
  assert failed.failed and row == -1
  assert failed.state == CL and failed.colour == G and failed.positioned
  assert not lit(failed) and led_colour(failed) == X  # seen as a robot with its LEDs off
  later, row = fail(failed, new, row, np.float32(0.99), knob(), P)  # no failure draw needed
  assert later.failed and later.state == CL and row == -1
  kept, row = fail(ctrl, new, np.int32(3), np.float32(0.06), k, P)
  assert not kept.failed and kept.state == BE and row == 3
