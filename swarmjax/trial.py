"""One trial: placement, the control step (perceive -> transition -> behave -> actuate ->
physics) and the rollout as a ``lax.scan`` over control steps.

Everything here is written for a single trial; ``swarmjax.batch`` vmaps it over seeds and
parameter pairs. Random streams depend on the seed alone (common random numbers): the seed's
key is split into a placement key and a run key; step ``t`` uses ``fold_in(run_key, t)``, split
once per robot, and each robot's key is split into camera, proximity and decision keys.
"""

import dataclasses
from typing import NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from swarmjax import metrics, world
from swarmjax.behaviours import behaviour, wheel_speeds
from swarmjax.codes import Colour, N_COLOURS, N_STATES
from swarmjax.config import Params, Physics, Setup
from swarmjax.controller import Controller, initial_controller, led_colour, transition
from swarmjax.perception import Objects, Scene, add_camera_noise, add_proximity_noise, \
  camera, proximity

PLACEMENT_CANDIDATES = 64  # rejection-sampling candidates per robot
PLACEMENT_MARGIN = 1e-3  # m of free space around each placed robot


@dataclasses.dataclass(frozen=True)
class World:
  """Static description of a compiled trial: setup, parameters, physics and the MJX model."""

  setup: Setup
  params: Params
  physics: Physics

  @property
  def n_robots(self) -> int:
    return self.setup.n_robots

  def palette(self) -> np.ndarray:
    """(N_COLOURS,) bool: the colours that can be perceived in this world."""
    colours = [Colour.EXPLORER, Colour.BLUE, Colour.GREEN, Colour.RED, Colour.NEST]
    if self.setup.has_prey:
      colours.append(Colour.PREY)
    return np.isin(np.arange(N_COLOURS), colours)

  def static_centres(self) -> np.ndarray:
    """(2, 2): nest and prey centres (the prey parked far away when absent)."""
    prey = world.prey_position(self.setup, self.params)
    return np.stack([world.nest_position(), np.nan_to_num(prey, nan=1e6)])


class Trace(NamedTuple):
  """Per-step record of a trial (leading axis: control step), taken before each step acts.

  pose (T, n, 3); ctrl: the Controller registers, each (T, n); row: table row that fired at the
  step (T, n) (-1 none); wheels (T, n, 2); min_gap (T,) smallest body gap over the step's
  substeps (m, negative = overlap); seen (T, n, n_obj) noise-free visibility.
  """

  pose: jax.Array
  ctrl: Controller
  row: jax.Array
  wheels: jax.Array
  min_gap: jax.Array
  seen: jax.Array


class Outcome(NamedTuple):
  """Per-trial results (scalars; state_counts (N_STATES,)), at the end unless said otherwise.

  chain_length: members of the longest connected chain; completion_time: first time (s) a
  connected member saw the prey, the horizon when never; max_penetration: deepest overlap of
  two bodies over the whole trial (m).
  """

  n_chains: jax.Array
  max_distance: jax.Array
  chain_length: jax.Array
  success: jax.Array
  completion_time: jax.Array
  max_penetration: jax.Array
  nan: jax.Array
  placement_failed: jax.Array
  state_counts: jax.Array


def place_robots(key, w: World):
  """Uniform random non-overlapping placement within ``r_init`` of the nest centre.

  Returns (pose (n, 3), failed) where ``failed`` is True if some robot found no free spot among
  its candidates (``Setup.check`` rules out crowded setups before any compute).
  """
  p, n = w.params, w.n_robots
  k_pos, k_heading = jax.random.split(key)
  robot_keys = jax.random.split(k_pos, n)
  nest, prey = w.static_centres()
  clearance_static = np.array([p.r_nest, p.r_prey]) + p.r_sbot + PLACEMENT_MARGIN

  def place(i, carry):
    centres, failed = carry
    k_r, k_a = jax.random.split(robot_keys[i])
    r = p.r_init * jnp.sqrt(jax.random.uniform(k_r, (PLACEMENT_CANDIDATES,)))
    a = 2 * jnp.pi * jax.random.uniform(k_a, (PLACEMENT_CANDIDATES,))
    cand = jnp.stack([r * jnp.cos(a), r * jnp.sin(a)], -1) + nest
    to_static = jnp.linalg.norm(cand[:, None] - jnp.stack([nest, prey])[None], axis=-1)
    ok = jnp.all(to_static >= clearance_static, axis=-1)
    to_robots = jnp.linalg.norm(cand[:, None] - centres[None], axis=-1)
    placed = jnp.arange(n) < i
    ok &= jnp.all(~placed[None] | (to_robots >= 2 * p.r_sbot + PLACEMENT_MARGIN), axis=-1)
    centres = centres.at[i].set(cand[jnp.argmax(ok)])
    return centres, failed | ~ok.any()

  centres, failed = jax.lax.fori_loop(0, n, place, (jnp.zeros((n, 2)), jnp.asarray(False)))
  heading = 2 * jnp.pi * jax.random.uniform(k_heading, (n,))
  return jnp.concatenate([centres, heading[:, None]], -1), failed


def make_scene(pose, ctrl: Controller, w: World) -> Scene:
  """The objects the cameras see: robots (LED colours), nest, prey."""
  p, n = w.params, w.n_robots
  centre = jnp.concatenate([pose[:, :2], jnp.asarray(w.static_centres(), pose.dtype)])
  radius = jnp.concatenate([jnp.full(n, p.r_sbot), jnp.array([p.r_nest, p.r_prey])])
  colour = jnp.concatenate([led_colour(ctrl), jnp.array([Colour.NEST, Colour.PREY])])
  present = jnp.concatenate([jnp.ones(n + 1, bool), jnp.array([w.setup.has_prey])])
  return Scene(centre=centre, radius=radius.astype(pose.dtype), colour=colour.astype(jnp.int32),
               present=present)


def observe(pose, scene: Scene, w: World) -> Objects:
  """Noise-free camera of every robot: Objects with arrays (n, n_obj)."""
  return jax.vmap(camera, in_axes=(0, 0, None, None))(jnp.arange(w.n_robots), pose, scene,
                                                      w.params)


def control(ctrl: Controller, pose, truth: Objects, scene: Scene, key, p_expl_chain,
            p_chain_expl, step, strategy: str, w: World):
  """Perception noise, transition and behaviour of every robot for one control step.

  Returns (new controller, fired table rows (n,), wheel speeds (n, 2)).
  """
  p = w.params
  palette = jnp.asarray(w.palette())

  def one_robot(index, pose_i, truth_i, ctrl_i, key_i):
    k_cam, k_prox, k_u = jax.random.split(key_i, 3)
    seen_i = add_camera_noise(k_cam, truth_i, palette, p)
    activation = add_proximity_noise(k_prox, proximity(index, pose_i, scene, p), p)
    new, row = transition(ctrl_i, seen_i, decision_draw(k_u), p_expl_chain, p_chain_expl, step,
                          p)
    wheels = wheel_speeds(behaviour(new, seen_i, activation, strategy, p))
    return new, row, wheels

  return jax.vmap(one_robot)(jnp.arange(w.n_robots), pose, truth, ctrl,
                             robot_keys(key, w.n_robots))


def robot_keys(step_key, n_robots: int):
  """One key per robot for a control step, from that step's key."""
  return jax.random.split(step_key, n_robots)


def decision_draw(key):
  """The uniform draw ``u`` a robot compares with the probabilities (conditions 1 and 2)."""
  return jax.random.uniform(key)


def streams(seed):
  """(placement key, run key) of a trial: everything random derives from the seed alone."""
  return jax.random.split(jax.random.key(seed))


def decision_draws(seed, n_steps: int, n_robots: int):
  """(n_steps, n_robots) of the ``u`` draws the rollout makes, for the NumPy reference."""
  _, run_key = streams(seed)

  def at(t):
    keys = robot_keys(jax.random.fold_in(run_key, t), n_robots)
    return jax.vmap(lambda k: decision_draw(jax.random.split(k, 3)[2]))(keys)

  return jax.vmap(at)(jnp.arange(n_steps))


def rollout(mjx_model, seed, p_expl_chain, p_chain_expl, w: World, n_steps: int,
            record: bool = False, start: Optional[tuple] = None):
  """Simulates one trial for ``n_steps`` control steps. Returns (Outcome, Trace or None).

  ``start``: optional (pose (n, 3), Controller) replacing the random placement and the all-
  forward-explorer start, for scripted scenarios; the seed still drives every random draw.
  """
  p = w.params
  place_key, run_key = streams(seed)
  if start is None:
    pose0, placement_failed = place_robots(place_key, w)
    ctrl0 = initial_controller(w.n_robots)
  else:
    pose0, ctrl0, placement_failed = jnp.asarray(start[0]), start[1], jnp.asarray(False)
  data0 = world.initial_data(mjx_model, pose0)
  nest_centre = jnp.asarray(world.nest_position(), pose0.dtype)

  def step(carry, t):
    data, ctrl, success_step, min_gap, nan = carry
    pose = world.pose(data)
    scene = make_scene(pose, ctrl, w)
    truth = observe(pose, scene, w)
    reached = metrics.goal_reached(ctrl, truth) & (success_step < 0) if w.setup.has_prey \
      else jnp.asarray(False)
    success_step = jnp.where(reached, t, success_step)
    new_ctrl, rows, wheels = control(ctrl, pose, truth, scene, jax.random.fold_in(run_key, t),
                                     p_expl_chain, p_chain_expl, t, w.setup.strategy, w)
    data, gap = world.physics_step(mjx_model, data, wheels, p, w.physics)
    nan = nan | jnp.isnan(data.qpos).any() | jnp.isnan(data.qvel).any()
    trace = Trace(pose=pose, ctrl=ctrl, row=rows, wheels=wheels, min_gap=gap,
                  seen=truth.seen) if record else None
    return (data, new_ctrl, success_step, jnp.minimum(min_gap, gap), nan), trace

  init = (data0, ctrl0, jnp.asarray(-1, jnp.int32),
          jnp.asarray(jnp.inf, pose0.dtype), jnp.asarray(False))
  (data, ctrl, success_step, min_gap, nan), trace = jax.lax.scan(
      step, init, jnp.arange(n_steps, dtype=jnp.int32))

  pose = world.pose(data)
  truth = observe(pose, make_scene(pose, ctrl, w), w)
  if w.setup.has_prey:
    reached = metrics.goal_reached(ctrl, truth) & (success_step < 0)
    success_step = jnp.where(reached, n_steps, success_step)
  success = success_step >= 0
  outcome = Outcome(
      n_chains=metrics.n_chains(ctrl, truth).astype(jnp.int32),
      max_distance=metrics.max_distance(ctrl, truth, pose[:, :2], nest_centre),
      chain_length=metrics.chain_depth(ctrl, truth).max(),
      success=success,
      completion_time=jnp.where(success, success_step, n_steps) * p.t_control,
      max_penetration=jnp.maximum(-min_gap, 0.0),
      nan=nan,
      placement_failed=placement_failed,
      state_counts=(ctrl.state[:, None] == jnp.arange(N_STATES)[None]).sum(0).astype(jnp.int32))
  return outcome, trace
