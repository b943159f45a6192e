"""Batches of trials: one compiled program per (scene, parameters, horizon), vmapped over
trials, each trial a seed and its knobs (the probabilities, the strategy's terms, the model's
readings; swarmjax.knobs).

    outcome = run_batch(Setup(10, "moving", prey_distance=2.277), seeds, p_ec, p_ce, 10_000)
    frame = outcome_frame(Setup(...), seeds, p_ec, p_ce, outcome)
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd

from swarmjax import world
from swarmjax.codes import State
from swarmjax.config import Model, Params, Physics, Setup, check_probabilities, setup_id
from swarmjax.controller import Cond
from swarmjax.knobs import as_jax, knobs, one
from swarmjax.schema import conform
from swarmjax.metrics import Outcome
from swarmjax.trial import World, rollout


def compiled_batch(setup: Setup, params: Params, physics: Physics, n_steps: int,
                   record: bool = False):
  """(mjx_model, jitted fn(mjx_model, seeds, knobs) -> (Outcome, Trace)) for a setup's scene,
  ``mjx_model`` a ``world.PhysicsModel``: one program serves every strategy and model reading
  (they come in ``knobs``).

  The MJX model is an argument rather than a captured constant: XLA then treats its arrays as
  inputs, which compiles and runs much faster than folding them into the program.
  """
  return _compiled_batch(setup.scene(), params, physics, n_steps, record)


@functools.lru_cache(maxsize=32)
def _compiled_batch(scene: Setup, params: Params, physics: Physics, n_steps: int, record: bool):
  _, mjx_model = world.build_model(scene, params, physics)
  w = World(scene, params, physics)
  trial = functools.partial(rollout, w=w, n_steps=n_steps, record=record)
  return mjx_model, jax.jit(jax.vmap(trial, in_axes=(None, 0, 0)))


@functools.lru_cache(maxsize=8)
def _compiled_scenario(scene: Setup, params: Params, physics: Physics, n_steps: int):
  _, mjx_model = world.build_model(scene, params, physics)
  w = World(scene, params, physics)

  def trial(mjx_model, seed, k, pose, ctrl):
    return rollout(mjx_model, seed, k, w, n_steps, record=True, start=(pose, ctrl))

  return mjx_model, jax.jit(trial)


def run_scenario(setup: Setup, pose, ctrl, n_steps: int, seed: int = 0, p_expl_chain=0.01,
                 p_chain_expl=0.001, params: Params = Params(), physics: Physics = Physics(),
                 model: Model = Model()):
  """One scripted trial from a given pose (n, 3) and controller; returns (Outcome, Trace)."""
  seeds, p_ec, p_ce = validate_batch(setup, params, [seed], p_expl_chain, p_chain_expl, n_steps)
  mjx_model, fn = _compiled_scenario(setup.scene(), params, physics, int(n_steps))
  k = as_jax(one(knobs(setup.strategy, model, p_ec, p_ce), 0))
  outcome, trace = fn(mjx_model, seeds[0], k, jnp.asarray(pose, jnp.float32), ctrl)
  return jax.tree_util.tree_map(np.asarray, (outcome, trace))


def validate_batch(setup: Setup, params: Params, seeds, p_expl_chain, p_chain_expl,
                   n_steps) -> tuple:
  """Checks inputs before any compute; returns them as numpy arrays of one length."""
  setup.check(params)
  if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
    raise ValueError(f"n_steps must be an integer >= 1, got {n_steps!r}")
  seeds = np.asarray(seeds)
  if seeds.dtype.kind not in "iu":
    raise ValueError(f"seeds must be integers, got dtype {seeds.dtype}")
  if seeds.size and (seeds.min() < 0 or seeds.max() >= 2**31):
    raise ValueError("seeds must lie in [0, 2**31)")
  p_ec = np.broadcast_to(np.asarray(p_expl_chain, float), seeds.shape)
  p_ce = np.broadcast_to(np.asarray(p_chain_expl, float), seeds.shape)
  check_probabilities("P_expl->chain", p_ec)
  check_probabilities("P_chain->expl", p_ce)
  if seeds.ndim != 1:
    raise ValueError(f"seeds must be one-dimensional, got shape {seeds.shape}")
  return seeds.astype(np.int32), p_ec.astype(np.float32), p_ce.astype(np.float32)


def run_batch(setup: Setup, seeds, p_expl_chain, p_chain_expl, n_steps: int,
              params: Params = Params(), physics: Physics = Physics(), record: bool = False,
              model: Model = Model(), strategies=None):
  """Runs one trial per entry of ``seeds`` (probabilities broadcast to its shape).

  ``model``: one Model, or one per trial; ``strategies``: one strategy name per trial instead of
  ``setup.strategy`` (a batch may mix them: they share the compiled program).
  Returns an ``Outcome`` of numpy arrays with a leading trial axis (and the ``Trace`` too when
  ``record``).
  """
  seeds, p_ec, p_ce = validate_batch(setup, params, seeds, p_expl_chain, p_chain_expl, n_steps)
  strategy = setup.strategy if strategies is None else list(strategies)
  if strategy is None:
    raise ValueError("a setup without a strategy needs one strategy per trial (strategies=)")
  k = knobs(strategy, model if isinstance(model, Model) else list(model), p_ec, p_ce)
  if k.p_expl_chain.shape != seeds.shape:
    raise ValueError(f"{seeds.shape[0]} seeds but knobs for shape {k.p_expl_chain.shape}")
  mjx_model, fn = compiled_batch(setup, params, physics, int(n_steps), record)
  outcome, trace = fn(mjx_model, jnp.asarray(seeds), as_jax(k))
  outcome = Outcome(*(np.asarray(x) for x in outcome))
  if record:
    return outcome, jax.tree_util.tree_map(np.asarray, trace)
  return outcome


def outcome_frame(setup: Setup, seeds, p_expl_chain, p_chain_expl, outcome: Outcome,
                  prey_label_cm=None, experiment=None) -> pd.DataFrame:
  """One row per trial, in the sweep tables' columns (``schema.TRIAL``): the setup, its
  inputs and its measures (SI units; ``prey_distance_cm`` is the prey's label, by default its
  distance in cm; ``experiment`` a name of swarmjax.design.EXPERIMENTS, by default the thesis's
  experiment with or without a prey)."""
  if experiment is None:
    experiment = "goal_search" if setup.has_prey else "chain_formation"
  seeds = np.asarray(seeds)
  counts = np.asarray(outcome.state_counts)
  if setup.has_prey and prey_label_cm is None:
    prey_label_cm = round(setup.prey_distance * 100, 6)
  frame = pd.DataFrame({
      "setup_id": setup_id(experiment, setup.strategy, setup.n_robots,
                           None if not setup.has_prey else prey_label_cm),
      "experiment": experiment,
      "strategy": setup.strategy,
      "n_robots": setup.n_robots,
      "prey_distance_cm": np.nan if prey_label_cm is None else float(prey_label_cm),
      "prey_distance_m": np.nan if setup.prey_distance is None else setup.prey_distance,
      "p_expl_chain": np.broadcast_to(np.asarray(p_expl_chain, float), seeds.shape),
      "p_chain_expl": np.broadcast_to(np.asarray(p_chain_expl, float), seeds.shape),
      "seed": seeds,
      "n_chains": outcome.n_chains,
      "max_distance_m": outcome.max_distance,
      "chain_length": outcome.chain_length,
      "success": outcome.success,
      "completion_time_s": outcome.completion_time,
      "max_penetration_m": outcome.max_penetration,
      "nan": outcome.nan,
      "placement_failed": outcome.placement_failed,
  })
  for state in State:
    frame[f"final_{state.name.lower()}"] = counts[:, state]
  frame = frame.assign(**diagnostic_columns(outcome))
  return conform(frame)


def diagnostic_columns(outcome: Outcome) -> dict:
  """The per-trial diagnostics as named columns (docs/model.md, "Diagnostics")."""
  columns = {"max_distance_any_m": outcome.max_distance_any, "n_lit": outcome.n_lit,
             "n_connected": outcome.n_connected, "lit_mean": outcome.lit_mean,
             "connected_mean": outcome.connected_mean, "link_breaks": outcome.link_breaks}
  for state in State:
    columns[f"time_{state.name.lower()}"] = np.asarray(outcome.state_time)[:, state]
  for cond in Cond:
    columns[f"changes_{cond.name.lower()}"] = np.asarray(outcome.transitions)[:, cond]
  return columns
