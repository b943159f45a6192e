"""Per-step invariants of whole swarms, determinism and trial independence, and emergent
behaviour: 5 robots, every strategy, the default (noisy) model unless said otherwise."""

import os

import jax
import numpy as np
import pandas as pd
import pytest
from chains import bends, tail_rotation
from conftest import N_EMERGENT, noise_free_run, swarm_inputs, swarm_run

import swarmjax as sj
from swarmjax.sim.codes import SUCCESSOR, Colour, State

# MJX rollouts and their compiles: the quick subset (-m "not slow") leaves them out.
pytestmark = pytest.mark.slow

FE, BE = State.FORWARD_EXPLORER, State.BACKWARD_EXPLORER
CL, CNL = State.CHAIN_LAST, State.CHAIN_NOT_LAST
LC, LR = State.LOST_CHAIN, State.LOST_ROBOTS
# Written from docs/model.md (section 5) independently of the controller's table.
ALLOWED = {FE: {FE, CL, LC, LR}, BE: {BE, FE, LC, LR}, CL: {CL, CNL, FE, BE},
           CNL: {CNL, CL, BE}, LC: {LC, LR, FE, BE}, LR: {LR, LC, FE, BE}}


def trial(trace, b):
  return jax.tree_util.tree_map(lambda x: x[b], trace)


@pytest.mark.parametrize("strategy", sj.STRATEGIES)
def test_no_nan_no_overlap_wheels_in_range(strategy):
  _, outcome, trace = swarm_run(strategy)
  assert not outcome.nan.any() and np.isfinite(trace.pose).all()
  assert trace.min_gap.min() > -sj.MAX_OVERLAP_M
  assert outcome.max_penetration.max() < sj.MAX_OVERLAP_M
  assert np.abs(trace.wheels).max() <= 1.0
  assert not outcome.placement_failed.any()


@pytest.mark.parametrize("strategy", sj.STRATEGIES)
def test_state_changes_follow_the_table(strategy):
  _, _, trace = swarm_run(strategy)
  before, after = trace.ctrl.state[:, :-1], trace.ctrl.state[:, 1:]
  for src, targets in ALLOWED.items():
    moved_to = np.unique(after[before == src])
    assert set(moved_to.tolist()) <= {int(t) for t in targets}, (State(src), moved_to)
  pos_before, pos_after = trace.ctrl.positioned[:, :-1], trace.ctrl.positioned[:, 1:]
  joining = (before == CL) & ~pos_before
  assert set(np.unique(after[joining]).tolist()) <= {int(CL), int(FE)}
  assert not (pos_after & ~pos_before & (after != CL)).any()  # LEDs light up only as CHAIN_LAST
  assert not ((trace.ctrl.state == CNL) & ~trace.ctrl.positioned).any()
  assert not (((before == FE) & (after == CL)) & pos_after).any()  # joiners start unlit
  lost = np.isin(before, [LC, LR]) & np.isin(after, [FE, BE])
  assert (after[lost] == trace.ctrl.saved[:, :-1][lost]).all()  # back to the remembered sub-state
  # Every kind of transition happens somewhere in the batch.
  assert {(s, t) for s, t in zip(before[before != after], after[before != after])} >= {
      (FE, CL), (CL, FE), (CL, BE), (CL, CNL), (CNL, CL), (BE, FE)}


@pytest.mark.parametrize("strategy", sj.STRATEGIES)
def test_lit_members_follow_their_previous_members_colour(strategy):
  """Noise-free (a misread colour may legitimately start a wrong join in the noisy model)."""
  _, trace = noise_free_run(strategy)
  n = trace.ctrl.state.shape[-1]
  checked = 0
  for b in range(trace.ctrl.state.shape[0]):
    for t in range(trace.ctrl.state.shape[1]):
      lit = np.isin(trace.ctrl.state[b, t], [CL, CNL]) & trace.ctrl.positioned[b, t]
      for i in np.flatnonzero(lit):
        a, joined = trace.ctrl.anchor[b, t, i], trace.ctrl.join_step[b, t]
        if a == n:
          assert trace.ctrl.colour[b, t, i] == Colour.BLUE
        elif lit[a] and joined[a] < joined[i]:
          assert trace.ctrl.colour[b, t, i] == SUCCESSOR[trace.ctrl.colour[b, t, a]]
        else:
          continue
        checked += 1
  assert checked > 100


@pytest.mark.parametrize("strategy", sj.STRATEGIES)
def test_same_seed_repeats_and_trials_do_not_influence_each_other(strategy):
  outcome, trace = noise_free_run(strategy)
  # Trial 0 again, now beside other companions (and trial 2's seed with another pair).
  again, trace2 = noise_free_run(strategy, seeds=(0, 7, 2, 9),
                                 pairs=((1.0, 0.01), (0.01, 0.01), (1.0, 1.0), (0.1, 0.1)))
  jax.tree_util.tree_map(lambda a, b: np.testing.assert_array_equal(a[0], b[0]), trace, trace2)
  for a, b in zip(outcome, again):
    np.testing.assert_array_equal(a[0], b[0])
  # Common random numbers: same seed, same start, whatever the pair.
  np.testing.assert_array_equal(trace.pose[2, 0], trace2.pose[2, 0])
  assert not np.array_equal(trace.pose[2, -1], trace2.pose[2, -1])


def test_trial_alone_equals_trial_in_batch():
  """Alone (a batch of one: another compiled shape, so XLA may vectorise the float32 arithmetic
  differently) the trial takes every decision of its batched twin, and its positions agree to
  rounding for the first 4 s; after that the rounding grows, as any difference does in this
  scene (a joiner circling a member, a ray falling into the next 1-degree bin): 7.6 mm seen
  after 553 steps at 4 substeps of 25 ms, 2.1 mm after 600 at 5 of 20 ms. Within one batch
  shape, companions change no bit (above)."""
  outcome, trace = noise_free_run("moving")
  alone, trace1 = sj.run_batch(sj.Setup(5, "moving"), [0], 1.0, 0.01, 600,
                               params=sj.Params().noise_free(), record=True)
  np.testing.assert_array_equal(trace1.ctrl.state[0], trace.ctrl.state[0])
  np.testing.assert_allclose(trace1.pose[0, :40], trace.pose[0, :40], atol=1e-5)
  np.testing.assert_allclose(trace1.pose[0], trace.pose[0], atol=0.01)


# Emergent behaviour: 8 seeds at P_expl->chain = 0.01, P_chain->expl = 0.001, 3,000 steps.
def test_moving_chains_grow_and_turn_clockwise():
  _, outcome, trace = swarm_run("moving")
  long_chains = outcome.chain_length[:N_EMERGENT] >= 3
  assert long_chains.sum() >= 5, outcome.chain_length[:N_EMERGENT]
  turned = np.array([tail_rotation(trial(trace, b)) for b in range(N_EMERGENT)])
  assert (turned < 0).sum() >= 6, turned  # clockwise: negative angle about the nest
  assert turned.sum() < -2 * np.pi / 4


def mean_bend(strategy):
  _, _, trace = swarm_run(strategy)
  angles = [a for b in range(N_EMERGENT) for t in range(2000, 3000, 50)
            for a in bends(trial(trace, b), t)]
  assert len(angles) > 100
  return float(np.mean(angles))


def test_aligning_chains_are_straighter_than_static_ones():
  aligning, static = mean_bend("aligning"), mean_bend("static")
  assert aligning < 0.75 * static, (aligning, static)


def test_static_members_do_not_move():
  _, _, trace = swarm_run("static")
  lit = np.isin(trace.ctrl.state, [CL, CNL]) & trace.ctrl.positioned
  still = lit[:, 1:] & lit[:, :-1]
  step = np.linalg.norm(trace.pose[:, 1:, :, :2] - trace.pose[:, :-1, :, :2], axis=-1)
  # A lit static member stands still unless something pushes it.
  assert np.median(step[still]) < 1e-4


def test_scripted_chain_of_three_finds_the_prey_at_once():
  """A lit static chain nest -> blue -> green -> red pointing at a prey just within reach."""
  from scenes import member, swarm
  params = sj.Params()
  setup = sj.Setup(3, "static", prey_distance=params.prey_distance(3) - 0.01)
  step = params.d_chain + params.r_sbot
  pose = [[params.r_nest + params.d_chain + k * step, 0.0, np.pi / 2] for k in range(3)]
  ctrl = swarm(member(Colour.BLUE, CNL), member(Colour.GREEN, CNL), member(Colour.RED, CL))
  outcome, trace = sj.run_scenario(setup, pose, ctrl, 20, p_chain_expl=0.001,
                                   params=params.noise_free())
  assert outcome.success and outcome.completion_time == 0.0
  assert outcome.n_chains == 1 and outcome.chain_length == 3
  assert abs(outcome.max_distance - pose[2][0]) < 1e-3
  assert np.abs(trace.wheels).max() == 0  # static members stand still
  np.testing.assert_array_equal(trace.ctrl.state[-1], [CNL, CNL, CL])


def test_chain_diagnostics_of_two_standing_chains_that_miss_the_prey():
  """Two lit static chains of three, pointing up (90 degrees) and left (180), 1 cm beyond the
  exact reach of three members, the prey of the 180 cm setup on the right: not found, yet each
  chain has a prey of its own direction in view, so 2 of the 36 directions round the nest are
  reached; the needed chain stands from the start (noise-free)."""
  from scenes import member, swarm
  params = sj.Params()
  setup = sj.Setup(6, "static", prey_distance=params.prey_distance_for_label(180))
  step = params.d_chain + params.r_sbot
  radii = [params.r_nest + params.d_chain + 0.01 + k * step for k in range(3)]
  pose = ([[0.0, r, 0.0] for r in radii] + [[-r, 0.0, 0.0] for r in radii])
  chain = (member(Colour.BLUE, CNL), member(Colour.GREEN, CNL), member(Colour.RED, CL))
  outcome, _ = sj.run_scenario(setup, pose, swarm(*chain, *chain), 20, p_chain_expl=1e-9,
                               params=params.noise_free())
  assert not outcome.success and outcome.n_chains == 2
  assert outcome.directions_reached == pytest.approx(2 / 36)
  assert outcome.chain_length_max == 3 and outcome.needed_chain_time == 0.0
  assert outcome.chains_mean == 2 and outcome.chains_started == 0


def test_an_explorer_by_the_nest_starts_a_chain_and_is_counted_once():
  """One forward explorer beside the nest, P e->c 1: it joins the nest, finds its place and
  lights up as a first member (one chain started); a lone member cannot reach the 180 cm prey,
  so the needed chain never stands (the horizon) and chain formation reports no directions."""
  from scenes import robot, swarm
  params = sj.Params().noise_free()
  pose = [[params.r_nest + 0.1, 0.0, 0.0]]
  for setup in (sj.Setup(1, "static", prey_distance=params.prey_distance_for_label(180)),
                sj.Setup(1, "static")):
    outcome, trace = sj.run_scenario(setup, pose, swarm(robot()), 150, p_expl_chain=1.0,
                                     p_chain_expl=1e-9, params=params)
    assert trace.ctrl.positioned[-1, 0] and outcome.chains_started == 1
    assert outcome.chain_length_max == 1 and 0 < outcome.chains_mean < 1
    if setup.has_prey:
      assert outcome.needed_chain_time == pytest.approx(15.0) and not outcome.success
  assert np.isnan(outcome.directions_reached) and np.isnan(outcome.needed_chain_time)


def test_a_circling_joiner_spirals_clockwise_round_the_member_it_joined():
  """A lit head at d_chain from the nest and a joiner 15 cm from it, 80 degrees round from the
  outward direction, where a clockwise explorer first loses the nest from view (noise-free)."""
  from scenes import member, robot, swarm
  params = sj.Params()
  head = np.array([params.r_nest + params.d_chain + params.r_sbot, 0.0])
  start = np.radians(80)
  joiner = head + (params.d_expl + 2 * params.r_sbot) * np.array([np.cos(start), np.sin(start)])
  pose = [[*head, 0.0], [*joiner, 0.0]]
  ctrl = swarm(member(Colour.BLUE, CL), robot(CL, Colour.GREEN, positioned=False))
  bearing, lit = {}, {}
  for motion in ("away", "circling"):
    _, trace = sj.run_scenario(sj.Setup(2, "static"), pose, ctrl, 100,
                               params=params.noise_free(), model=sj.Model(joiner_motion=motion))
    rel = trace.pose[:, 1, :2] - trace.pose[:, 0, :2]
    bearing[motion] = np.degrees(np.arctan2(rel[:, 1], rel[:, 0]))
    lit[motion] = trace.ctrl.positioned[:, 1]
  # Moving straight out, the joiner keeps within about 10 degrees of where it started (it turns
  # on its wheels first); circling, it lights up 25 degrees or more further round, clockwise.
  assert np.abs(bearing["away"] - 80).max() < 15
  assert lit["circling"].any()
  assert bearing["circling"][np.argmax(lit["circling"])] < 80 - 25


def test_outcome_frame_has_the_sweep_tables_columns():
  setup, outcome, _ = swarm_run("moving")
  frame = sj.outcome_frame(setup, *swarm_inputs(), outcome)
  table = pd.read_parquet(os.path.join(os.path.dirname(__file__), "..", "results", "smoke",
                                       "chain_formation-moving-n5.parquet"))
  assert list(frame.columns) == list(table.columns)
  assert (frame["setup_id"] == "chain_formation-moving-n5").all()
  assert (frame.dtypes == table.dtypes).all()


def test_static_first_members_never_see_themselves_free_to_leave():
  """Why static finds the prey mostly early (docs/calibration.md, "Goal search"): explorers run
  out along the chains and back to the nest past the first members, so a first member that is a
  tail always sees an explorer (condition 2's second restriction) and never leaves; its chain's
  direction is fixed for the trial while the tails beyond it turn over. 10 robots, the committed
  grid's best static cell (P e->c 0.05, P c->e 0.5), the 180 cm prey."""
  params = sj.Params()
  setup = sj.Setup(10, "static", params.prey_distance_for_label(180))
  _, trace = sj.run_batch(setup, np.arange(4), 0.05, 0.5, 1500, params=params, record=True)
  n = setup.n_robots
  state, colour = trace.ctrl.state, trace.ctrl.colour
  lit = np.isin(state, [CL, CNL]) & trace.ctrl.positioned
  led = np.where(lit, colour, Colour.EXPLORER)[:, :, None, :]  # as each robot is seen
  seen = trace.seen[..., :n]
  sees_explorer = (seen & (led == Colour.EXPLORER)).any(-1)
  sees_next = (seen & (led == np.asarray(SUCCESSOR)[colour][..., None])).any(-1)
  free = ~sees_explorer & ~sees_next
  first = lit & (trace.ctrl.anchor == n)  # joined the nest
  later_tails = lit & (trace.ctrl.anchor != n) & (state == CL)
  assert first.sum(-1)[:, 500:].mean() > 1.5  # chains stand from the nest
  assert free[first].mean() < 0.01
  assert free[later_tails].mean() > 0.05  # where a chain's tails turn over


@pytest.mark.slow
def test_a_d_chain_neighbourhood_lets_tails_leave_from_under_their_joiners():
  """Why ``leave_neighbourhood=d_chain`` loses claims on the connected measure
  (docs/calibration.md, "Sensitivity"): a joiner on its way to its place is not always within
  ``d_chain`` of the member it joins, so under that reading the member may leave from under it;
  under the camera reading the joiner in view holds it. 5 robots, aligning, both probabilities
  0.2, the same 4 seeds each way, 100 s."""
  n, seeds = 5, np.arange(4)
  models = [sj.Model()] * 4 + [sj.Model(leave_neighbourhood="d_chain")] * 4
  _, trace = sj.run_batch(sj.Setup(n, "aligning"), np.tile(seeds, 2), 0.2, 0.2, 1000,
                          model=models, record=True)
  lit = np.isin(trace.ctrl.state, [CL, CNL]) & trace.ctrl.positioned
  left = lit[:, :-1] & ~lit[:, 1:]  # (trial, step, robot): a member that leaves at that step
  anchor = trace.ctrl.anchor[:, :-1]
  joiner = (trace.ctrl.state == CL) & ~trace.ctrl.positioned  # on its way, LEDs still off
  under = np.zeros(len(models), int)  # leaves with a joiner of the leaver on its way
  for b, t, a in zip(*np.nonzero(left)):
    under[b] += int(((anchor[b, t] == a) & joiner[b, t]).sum())
  camera, d_chain = under[:4].sum(), under[4:].sum()
  assert camera <= 2 and d_chain >= 6, (camera, d_chain)


def test_failed_robots_stand_still_unlit_for_good_and_fail_earlier_at_higher_rates():
  setup = sj.Setup(5, "moving")
  rates = np.array([0.0, 1e-9, 0.02, 0.2])  # 1e-9: no failure within the trial
  out, trace = sj.run_batch(setup, np.zeros(4, int), 0.05, 0.01, 200, record=True,
                            failure_rate=rates)
  failed = trace.ctrl.failed
  assert not failed[:2].any() and failed[3].all(axis=-1)[-1]
  assert (failed[:, 1:] >= failed[:, :-1]).all()  # never recovers
  # the failure draw leaves every other stream as it was
  np.testing.assert_array_equal(trace.pose[0], trace.pose[1])
  for name in ("state", "colour", "positioned"):
    np.testing.assert_array_equal(getattr(trace.ctrl, name)[0], getattr(trace.ctrl, name)[1])
  # common random numbers: the same draws, so a robot fails no later at a higher rate
  first = np.where(failed.any(1), failed.argmax(1), 10**6)  # (trial, robot) first failed step
  assert (first[3] <= first[2]).all() and (first[2] < 10**6).any()
  after = failed[:, 1:] & failed[:, :-1]
  moved = np.linalg.norm(trace.pose[:, 1:, :, :2] - trace.pose[:, :-1, :, :2], axis=-1)
  assert np.abs(trace.wheels[:, 1:][after]).max() == 0 and moved[after].max() < 1e-3
  assert out.n_lit[3] == 0  # all failed: none lit
  frozen = trace.ctrl.state[:, 1:][after] == trace.ctrl.state[:, :-1][after]
  assert frozen.all()
