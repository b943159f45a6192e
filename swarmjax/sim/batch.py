"""Batches of trials: one compiled program per (scene, parameters, horizon), vmapped over
trials, each trial a seed and its knobs (the probabilities, the strategy's terms, the model's
readings; swarmjax.sim.knobs).

    outcome = run_batch(Setup(10, "moving", prey_distance=2.277), seeds, p_ec, p_ce, 10_000)

``swarmjax.runs.frames.outcome_frame`` turns an outcome into a table.
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np

from swarmjax.checks import check_probabilities
from swarmjax.sim import world
from swarmjax.sim.knobs import as_jax, knobs, one
from swarmjax.sim.metrics import Outcome
from swarmjax.sim.model import Model
from swarmjax.sim.params import Params
from swarmjax.sim.physics import Physics
from swarmjax.sim.setup import Setup
from swarmjax.sim.trial import World, obstacle_field, rollout
from swarmjax.sim.trial import advance as trial_advance
from swarmjax.sim.trial import begin as trial_begin
from swarmjax.sim.trial import finish as trial_finish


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


@functools.lru_cache(maxsize=32)
def compiled_segments(setup: Setup, params: Params, physics: Physics, n_steps: int):
  """(mjx_model, begin, advance, finish): one trial's rollout (``trial.rollout``) as three
  jitted programs vmapped over a batch, for running it in segments of steps:
  ``begin(mjx_model, seeds) -> (carry, placement_failed)``, ``advance(length)(carry, t0,
  mjx_model, seeds, knobs) -> carry`` (steps t0 .. t0 + length - 1; one program a length) and
  ``finish(carry, placement_failed) -> Outcome``. The steps are those of one scan."""
  scene = setup.scene()
  _, mjx_model = world.build_model(scene, params, physics)
  w = World(scene, params, physics)
  begin = jax.jit(jax.vmap(lambda m, seed: trial_begin(m, seed, w), in_axes=(None, 0)))

  @functools.lru_cache(maxsize=4)
  def advance(length: int):
    def one(carry, t0, m, seed, k):
      return trial_advance(carry, t0, m, seed, k, w, length)[0]
    return jax.jit(jax.vmap(one, in_axes=(0, None, None, 0, 0)))

  finish = jax.jit(jax.vmap(lambda carry, failed: trial_finish(carry, failed, w, n_steps)))
  return mjx_model, begin, advance, finish


@functools.lru_cache(maxsize=8)
def _compiled_scenario(scene: Setup, params: Params, physics: Physics, n_steps: int):
  _, mjx_model = world.build_model(scene, params, physics)
  w = World(scene, params, physics)

  def trial(mjx_model, seed, k, pose, ctrl, obstacles, prey_centre):
    start = (pose, ctrl) if obstacles is None else (pose, ctrl, obstacles)
    if prey_centre is not None:
      start = (*start[:2], start[2] if len(start) > 2 else obstacle_field(seed, w)[0],
               prey_centre)
    return rollout(mjx_model, seed, k, w, n_steps, record=True, start=start)

  return mjx_model, jax.jit(trial)


def run_scenario(setup: Setup, pose, ctrl, n_steps: int, seed: int = 0, p_expl_chain=0.01,
                 p_chain_expl=0.001, params: Params = Params(), physics: Physics = Physics(),
                 model: Model = Model(), failure_rate=0.0, obstacles=None, prey_centre=None):
  """One scripted trial from a given pose (n, 3) and controller; returns (Outcome, Trace).
  ``obstacles``: (setup.n_obstacles, 2) centres in place of the seed's draw; ``prey_centre``
  (2,): where the first prey stands, for a setup whose prey comes and goes."""
  if prey_centre is not None and not setup.dynamic_prey:
    raise ValueError("prey_centre places the first of a prey that comes and goes: the setup "
                     "needs dynamic_prey=True")
  seeds, p_ec, p_ce = validate_batch(setup, params, [seed], p_expl_chain, p_chain_expl, n_steps)
  mjx_model, fn = _compiled_scenario(setup.scene(), params, physics, int(n_steps))
  k = as_jax(one(knobs(setup.strategy, model, p_ec, p_ce, check_failure_rates(failure_rate)), 0))
  if obstacles is not None:
    obstacles = jnp.asarray(obstacles, jnp.float32).reshape(-1, 2)
    if obstacles.shape[0] != setup.n_obstacles:
      raise ValueError(f"{obstacles.shape[0]} obstacle centres for a setup of "
                       f"{setup.n_obstacles} obstacles")
  if prey_centre is not None:
    prey_centre = jnp.asarray(prey_centre, jnp.float32)
  outcome, trace = fn(mjx_model, seeds[0], k, jnp.asarray(pose, jnp.float32), ctrl, obstacles,
                      prey_centre)
  return jax.tree_util.tree_map(np.asarray, (outcome, trace))


def check_failure_rates(rate):
  """The failure rates (per robot and second) as an array, refused unless finite and >= 0."""
  rate = np.asarray(rate, float)
  if not np.all(np.isfinite(rate) & (rate >= 0)):
    raise ValueError(f"failure rates must be finite and >= 0 (per robot and second), got {rate}")
  return rate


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
              model: Model = Model(), strategies=None, failure_rate=0.0):
  """Runs one trial per entry of ``seeds`` (probabilities broadcast to its shape).

  ``model``: one Model, or one per trial; ``strategies``: one strategy name per trial instead of
  ``setup.strategy`` (a batch may mix them: they share the compiled program); ``failure_rate``:
  robot failures per robot and second, one or one per trial (0: none).
  Returns an ``Outcome`` of numpy arrays with a leading trial axis (and the ``Trace`` too when
  ``record``).
  """
  seeds, p_ec, p_ce = validate_batch(setup, params, seeds, p_expl_chain, p_chain_expl, n_steps)
  strategy = setup.strategy if strategies is None else list(strategies)
  if strategy is None:
    raise ValueError("a setup without a strategy needs one strategy per trial (strategies=)")
  k = knobs(strategy, model if isinstance(model, Model) else list(model), p_ec, p_ce,
            check_failure_rates(failure_rate))
  if k.p_expl_chain.shape != seeds.shape:
    raise ValueError(f"{seeds.shape[0]} seeds but knobs for shape {k.p_expl_chain.shape}")
  mjx_model, fn = compiled_batch(setup, params, physics, int(n_steps), record)
  outcome, trace = fn(mjx_model, jnp.asarray(seeds), as_jax(k))
  outcome = Outcome(*(np.asarray(x) for x in outcome))
  if record:
    return outcome, jax.tree_util.tree_map(np.asarray, trace)
  return outcome
