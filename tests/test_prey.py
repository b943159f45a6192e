"""Prey that comes and goes (swarmjax.sim.prey): found once and timed from its appearance,
gone after its hold or its timeout, placed only where it clears the robots, and the chain that
held it freed once it has left."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import swarmjax as sj
from swarmjax.sim import prey
from swarmjax.sim.codes import Colour, State

CL, CNL = State.CHAIN_LAST, State.CHAIN_NOT_LAST
P = sj.Params(prey_hold_s=1.0, prey_timeout_s=5.0)  # 10 and 50 control steps


def test_a_prey_is_found_once_timed_from_its_appearance_and_leaves_after_its_hold():
  state = prey.fixed((2.0, 0.0), True)._replace(since=jnp.int32(7))
  for t in range(7, 30):
    reached = jnp.asarray(t >= 12)  # a connected member perceives it from step 12 on
    state = prey.leave(prey.seen(state, reached, t), t, P)
    if t < 21:
      assert bool(state.present), t
  assert int(state.found) == 1 and int(state.wait) == 12 - 7  # found once, 5 steps after
  assert not bool(state.present) and int(state.held) == 10  # gone once held 10 steps
  np.testing.assert_array_equal(np.asarray(state.centre), prey.PARKING)


def test_an_unfound_prey_leaves_at_its_timeout_and_an_absent_one_is_never_found():
  state = prey.fixed((2.0, 0.0), True)
  for t in range(60):
    state = prey.leave(prey.seen(state, jnp.asarray(False), t), t, P)
    assert bool(state.present) == (t < 49), t
  state = prey.seen(state, jnp.asarray(True), 60)
  assert int(state.found) == 0 and int(state.held) == 0


def test_a_new_prey_appears_only_where_it_clears_every_robot():
  key = jax.random.key(3)
  radius = 2.0
  free, ok = prey.draw(key, radius, jnp.zeros((1, 2)), jnp.zeros((0, 2)), P)
  assert bool(ok) and np.linalg.norm(free) == pytest.approx(radius, rel=1e-6)
  # a robot standing where the first candidate would go sends the prey to another bearing
  blocked, ok = prey.draw(key, radius, free[None], jnp.zeros((0, 2)), P)
  assert bool(ok) and np.linalg.norm(blocked - free) >= P.r_prey + P.r_sbot + prey.PREY_CLEARANCE
  # robots all round the circle leave no room: the prey stays away and is tried again later
  ring = radius * np.stack([np.cos(np.linspace(0, 2 * np.pi, 80)),
                            np.sin(np.linspace(0, 2 * np.pi, 80))], -1)
  _, ok = prey.draw(key, radius, jnp.asarray(ring, jnp.float32), jnp.zeros((0, 2)), P)
  assert not bool(ok)
  absent = prey.fixed(prey.PARKING, False)
  assert not bool(prey.appear(absent, key, 5, radius, jnp.asarray(ring, jnp.float32),
                              jnp.zeros((0, 2)), P).present)
  placed = prey.appear(absent, key, 5, radius, jnp.zeros((1, 2)), jnp.zeros((0, 2)), P)
  assert bool(placed.present) and int(placed.since) == 5


@pytest.mark.slow
def test_the_chain_that_holds_a_prey_is_freed_once_it_leaves():
  # A lit static chain nest -> blue -> green -> red reaches a prey just within the tail's view.
  # P chain->expl 1: while the prey is there the tail sees it and stays; once it has been held
  # 1 s it leaves, and the tail, now seeing only its previous member, leaves at once.
  from scenes import member, swarm
  params = P.noise_free()
  distance = params.prey_distance(3) - 0.01
  setup = sj.Setup(3, "static", prey_distance=distance, dynamic_prey=True)
  step = params.d_chain + params.r_sbot
  pose = [[params.r_nest + params.d_chain + k * step, 0.0, np.pi / 2] for k in range(3)]
  ctrl = swarm(member(Colour.BLUE, CNL), member(Colour.GREEN, CNL), member(Colour.RED, CL))
  centre = (params.r_nest + distance + params.r_prey, 0.0)
  outcome, trace = sj.run_scenario(setup, pose, ctrl, 40, p_chain_expl=1.0, params=params,
                                   prey_centre=centre)
  lit = np.isin(trace.ctrl.state, [CL, CNL]) & trace.ctrl.positioned
  assert outcome.prey_found >= 1 and outcome.completion_time == 0.0
  np.testing.assert_allclose(trace.prey[:10], np.tile(centre, (10, 1)), atol=1e-6)
  assert lit[:10].all()  # held: the whole chain stays lit while the prey is there
  assert not np.allclose(trace.prey[11], centre)  # gone after 10 steps held (the next elsewhere)
  assert not lit[12:, 2].any()  # and the tail that held it has left


@pytest.mark.slow
def test_goal_search_with_prey_that_comes_and_goes_counts_each_found_prey():
  setup = sj.Setup(10, "moving", sj.Params().prey_distance_for_label(180), dynamic_prey=True)
  outcome = sj.run_batch(setup, [0, 1, 2, 3], 0.1, 0.01, 1500, params=P)
  assert (outcome.prey_found >= outcome.success).all() and outcome.prey_found.max() >= 2
  found = outcome.prey_found > 0
  assert (np.isnan(outcome.prey_wait) == ~found).all()
  assert (outcome.prey_wait[found] >= 0).all() and (outcome.prey_wait[found] <= 5.0).all()
  fixed = sj.run_batch(sj.Setup(10, "moving", setup.prey_distance), [0, 1], 0.1, 0.01, 300)
  np.testing.assert_array_equal(fixed.prey_found, fixed.success)
