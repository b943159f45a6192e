"""Differential tests: the JAX rollout against the plain NumPy + MuJoCo C reference, noise-free,
from the same start and with the same decision draws."""

import numpy as np
import pytest
from conftest import NOISE_FREE_PAIRS, NOISE_FREE_SEEDS, NOISE_FREE_STEPS, noise_free_run

import swarmjax as sj
from swarmjax.reference import ReferenceTrial
from swarmjax.sim.codes import Colour, State
from swarmjax.sim.trial import decision_draws

# MJX rollouts and their compiles: the quick subset (-m "not slow") leaves them out.
pytestmark = pytest.mark.slow

# Positions: MJX computes in float32, MuJoCo C in float64; contacts turn rounding into offsets of
# a few tenths of a millimetre (0.55 mm seen over these scenes), which free motion carries along.
# 2 mm leaves room for that and is still far below anything the controller resolves. States can
# part later, once such an offset tips a visibility or distance threshold (one of these twelve
# trials parts at step 263), so states are compared over the first 250 steps. Positions part
# first: at 4 substeps of 25 ms static's second trial keeps its states to step 250, but at step
# 238 one robot's wheels differ by 0.34 (an object at the edge of its view, seen by one
# implementation only; 0.1 mm apart before), and the positions drift 2.3-6.6 mm apart over the
# last 12 steps; so positions are compared over the first 230.
POSITION_TOLERANCE = 0.002
AGREE_STEPS = 250
POSITION_STEPS = 230


def jax_leds(trace, b, t):
  lit = np.isin(trace.ctrl.state[b, t], [State.CHAIN_LAST, State.CHAIN_NOT_LAST]) & \
      trace.ctrl.positioned[b, t]
  return np.where(lit, trace.ctrl.colour[b, t], Colour.EXPLORER)


@pytest.mark.parametrize("strategy", sj.STRATEGIES)
def test_reference_agrees_with_jax_step_by_step(strategy):
  _, trace = noise_free_run(strategy)
  params = sj.Params().noise_free()
  n = trace.ctrl.state.shape[-1]
  changes = 0
  for b, (seed, (p_ec, p_ce)) in enumerate(zip(NOISE_FREE_SEEDS, NOISE_FREE_PAIRS)):
    draws = np.asarray(decision_draws(seed, NOISE_FREE_STEPS, n))
    ref = ReferenceTrial(sj.Setup(n, strategy), params, sj.Physics(), trace.pose[b, 0], seed,
                         p_ec, p_ce, draws=draws)
    for t in range(1, AGREE_STEPS + 1):
      ref.step()
      states, leds = ref.states()
      np.testing.assert_array_equal(states, trace.ctrl.state[b, t], err_msg=f"trial {b} step {t}")
      np.testing.assert_array_equal(leds, jax_leds(trace, b, t), err_msg=f"trial {b} step {t}")
      if t <= POSITION_STEPS:
        xy = ref.data.qpos.reshape(n, 3)[:, :2]
        assert np.abs(xy - trace.pose[b, t, :, :2]).max() < POSITION_TOLERANCE, (b, t)
    states = trace.ctrl.state[b]
    changes += int((states[1:AGREE_STEPS + 1] != states[:AGREE_STEPS]).sum())
  assert changes > 20  # the comparison covered real controller activity


@pytest.mark.parametrize("join_count, joins", [("with_nest", False), ("robots", True)])
def test_reference_join_count_beside_the_nest(join_count, joins):
  # The rule of tests/test_controller.py in the reference's own branches: a forward explorer that
  # sees the nest and one lit blue member joins it only when the nest is left out of the count.
  from swarmjax.reference.numpy_sim import Perceived, Robot
  setup = sj.Setup(3, "aligning")
  pose = np.array([[0.4, 0.0, 0.0], [0.0, 0.4, 0.0], [-0.4, 0.0, 0.0]])
  ref = ReferenceTrial(setup, sj.Params(), sj.Physics(), pose,
                       model=sj.Model(join_count=join_count))
  explorer = Robot()
  seen = [Perceived(1, Colour.BLUE, 0.3, 2.0), Perceived(3, Colour.NEST, 0.3, 0.0)]
  ref.transition(0, explorer, seen, 0.0)
  assert (explorer.state == State.CHAIN_LAST) == joins
  assert explorer.colour == (Colour.GREEN if joins else Colour.NONE)


@pytest.mark.parametrize("adaptation, u, joins", [("fixed", 0.2, False), ("crowding", 0.2, True),
                                                 ("crowding", 0.3, False)])
def test_reference_join_adaptation_among_explorers(adaptation, u, joins):
  # tests/test_controller.py's crowding rule in the reference: the nest and two robots with
  # their LEDs off in view at P 0.1 give 1 - 0.9^3 = 0.271 under "crowding".
  from swarmjax.reference.numpy_sim import Perceived, Robot
  pose = np.array([[0.4, 0.0, 0.0], [0.0, 0.4, 0.0], [-0.4, 0.0, 0.0]])
  ref = ReferenceTrial(sj.Setup(3, "aligning"), sj.Params(), sj.Physics(), pose,
                       p_expl_chain=0.1, model=sj.Model(join_adaptation=adaptation))
  explorer = Robot()
  seen = [Perceived(1, Colour.EXPLORER, 0.3, 2.0), Perceived(2, Colour.EXPLORER, 0.3, -2.0),
          Perceived(3, Colour.NEST, 0.3, 0.0)]
  ref.transition(0, explorer, seen, u)
  assert (explorer.state == State.CHAIN_LAST) == joins


@pytest.mark.parametrize("neighbourhood, leaves", [("camera", False), ("d_chain", False),
                                                   ("proximity", True)])
def test_reference_leave_neighbourhood_of_a_passing_explorer(neighbourhood, leaves):
  # tests/test_controller.py's rule in the reference: a green tail that sees its blue previous
  # and an explorer passing 0.3 m away leaves only where the neighbourhood is the proximity range.
  from swarmjax.reference.numpy_sim import Perceived, Robot
  pose = np.array([[0.4, 0.0, 0.0], [0.0, 0.4, 0.0], [-0.4, 0.0, 0.0]])
  ref = ReferenceTrial(sj.Setup(3, "aligning"), sj.Params(), sj.Physics(), pose,
                       p_chain_expl=1.0, model=sj.Model(leave_neighbourhood=neighbourhood))
  tail = Robot()
  tail.state, tail.colour, tail.positioned = State.CHAIN_LAST, Colour.GREEN, True
  seen = [Perceived(1, Colour.BLUE, 0.4, 0.0), Perceived(2, Colour.EXPLORER, 0.3, 1.0)]
  ref.transition(0, tail, seen, 0.0)
  assert (tail.state == State.BACKWARD_EXPLORER) == leaves
