"""One trial: placement, the control step (perceive -> transition -> behave -> actuate ->
physics) and the rollout as a ``lax.scan`` over control steps.

Everything here is written for a single trial; ``swarmjax.sim.batch`` vmaps it over seeds and
parameter pairs. Random streams depend on the seed alone (common random numbers): the seed's
key is split into a placement key and a run key; step ``t`` uses ``fold_in(run_key, t)``, split
once per robot, and each robot's key is split into camera, proximity and decision keys; the
failure draw folds a constant into the robot's key, so it leaves the other streams as they are
and a robot fails at the same or an earlier step at any higher failure rate.
"""

import dataclasses
import functools
from typing import NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from swarmjax.sim import arena, fused_camera, metrics, prey, world
from swarmjax.sim.behaviours import behaviour, wheel_speeds
from swarmjax.sim.codes import N_COLOURS, N_STATES, Colour
from swarmjax.sim.controller import (
  TABLE_COND,
  Cond,
  Controller,
  fail,
  initial_controller,
  led_colour,
  lit,
  transition,
)
from swarmjax.sim.knobs import Knobs
from swarmjax.sim.params import Params
from swarmjax.sim.perception import (
  Objects,
  Scene,
  add_camera_noise,
  add_proximity_noise,
  camera,
  proximity,
)
from swarmjax.sim.physics import Physics
from swarmjax.sim.setup import Setup

# Physics.camera -> (physics -> the camera of one robot: (index, pose, scene, params) -> Objects).
CAMERA_FUNCTIONS = {
    "xla": lambda physics: camera,
    "fused": lambda physics: functools.partial(fused_camera.camera,
                                               num_warps=physics.camera_threads // 32)}
PLACEMENT_CANDIDATES = 64  # rejection-sampling candidates per robot
PLACEMENT_MARGIN = 1e-3  # m of free space around each placed robot
FAILURE_STREAM = 0x0FA1  # folded into a robot's step key for its failure draw


@dataclasses.dataclass(frozen=True)
class World:
  """Static description of a compiled trial: setup, parameters, physics and the MJX model."""

  setup: Setup
  params: Params
  physics: Physics

  @property
  def n_robots(self) -> int:
    return self.setup.n_robots

  def members_needed(self) -> Optional[int]:
    """The fewest aligned members that span the prey's distance (None without a prey)."""
    return metrics.members_needed(self.setup.prey_distance, self.params)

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
  substeps (m, negative = overlap); seen (T, n, n_obj) noise-free visibility; connected (T, n)
  lit members linked to the nest; prey (T, 2) the prey's centre (NaN while there is none).
  """

  pose: jax.Array
  ctrl: Controller
  row: jax.Array
  wheels: jax.Array
  min_gap: jax.Array
  seen: jax.Array
  connected: jax.Array
  prey: jax.Array


class Carry(NamedTuple):
  """What the rollout's scan carries from one control step to the next (one trial).

  data: MJX data; ctrl: Controller (n,); obstacles: (n_obstacles, 2) the trial's obstacle
  centres (swarmjax.sim.arena); prey: the prey's prey.PreyState (fixed unless
  ``Setup.dynamic_prey``); success_step: first step a connected member saw the
  prey (-1 none); min_gap: smallest body gap so far (m); nan: a NaN appeared; connected (n,):
  connected members at the previous step; tallies of the diagnostics (see metrics.Outcome):
  state_steps (N_STATES,), lit_steps, connected_steps, link_breaks, transitions (len(Cond),),
  longest (the longest connected chain so far), needed_step (first step a connected chain had
  the members the prey needs, -1 none), chains_steps, chains_started and reached
  (metrics.N_DIRECTIONS,) bool.
  """

  data: object
  ctrl: Controller
  obstacles: jax.Array
  prey: prey.PreyState
  success_step: jax.Array
  min_gap: jax.Array
  nan: jax.Array
  connected: jax.Array
  state_steps: jax.Array
  lit_steps: jax.Array
  connected_steps: jax.Array
  link_breaks: jax.Array
  transitions: jax.Array
  longest: jax.Array
  needed_step: jax.Array
  chains_steps: jax.Array
  chains_started: jax.Array
  reached: jax.Array


def place_robots(key, w: World):
  """Uniform random non-overlapping placement within ``Params.placement_radius`` (``r_init``,
  or wider for a large group under ``r_init_rule="scaled"``) of the nest centre.

  Returns (pose (n, 3), failed) where ``failed`` is True if some robot found no free spot among
  its candidates (``Setup.check`` rules out crowded setups before any compute).
  """
  p, n = w.params, w.n_robots
  radius = p.placement_radius(n)
  k_pos, k_heading = jax.random.split(key)
  robot_keys = jax.random.split(k_pos, n)
  nest, prey = w.static_centres()
  clearance_static = np.array([p.r_nest, p.r_prey]) + p.r_sbot + PLACEMENT_MARGIN

  def place(i, carry):
    centres, failed = carry
    k_r, k_a = jax.random.split(robot_keys[i])
    r = radius * jnp.sqrt(jax.random.uniform(k_r, (PLACEMENT_CANDIDATES,)))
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


def make_scene(pose, ctrl: Controller, w: World, obstacles=None, prey_state=None) -> Scene:
  """The objects the cameras see: robots (LED colours), nest, prey (where ``prey_state``, a
  prey.PreyState, is given, the prey it holds; else the setup's fixed one), the obstacles
  (n_obstacles, 2) of the trial (none where None) and the arena's walls."""
  p, n = w.params, w.n_robots
  k = 0 if obstacles is None else obstacles.shape[0]
  statics = jnp.asarray(w.static_centres(), pose.dtype)
  has_prey = jnp.array([w.setup.has_prey])
  if prey_state is not None:
    statics = statics.at[1].set(prey_state.centre.astype(pose.dtype))
    has_prey = prey_state.present[None]
  centre = jnp.concatenate([pose[:, :2], statics] + ([obstacles.astype(pose.dtype)] if k else []))
  radius = jnp.concatenate([jnp.full(n, p.r_sbot), jnp.array([p.r_nest, p.r_prey]),
                            jnp.full(k, p.r_obstacle)])
  colour = jnp.concatenate([led_colour(ctrl), jnp.array([Colour.NEST, Colour.PREY]),
                            jnp.full(k, Colour.NONE)])
  present = jnp.concatenate([jnp.ones(n + 1, bool), has_prey, jnp.ones(k, bool)])
  wall = arena.walls(p)
  return Scene(centre=centre, radius=radius.astype(pose.dtype), colour=colour.astype(jnp.int32),
               present=present, walls=jnp.asarray(wall, pose.dtype) if wall.shape[0] else None)


def observe(pose, scene: Scene, w: World) -> Objects:
  """Noise-free camera of every robot: Objects with arrays (n, n_obj)."""
  fn = CAMERA_FUNCTIONS[w.physics.resolved_camera(jax.default_backend())](w.physics)
  return jax.vmap(fn, in_axes=(0, 0, None, None))(
      jnp.arange(w.n_robots), pose, scene, w.params)


def control(ctrl: Controller, pose, truth: Objects, scene: Scene, key, knobs: Knobs, step,
            w: World):
  """Perception noise, transition and behaviour of every robot for one control step.

  Returns (new controller, fired table rows (n,), wheel speeds (n, 2)).
  """
  p = w.params
  palette = jnp.asarray(w.palette())

  def one_robot(index, pose_i, truth_i, ctrl_i, key_i):
    k_cam, k_prox, k_u = jax.random.split(key_i, 3)
    perceived = add_camera_noise(k_cam, truth_i, palette, p)
    activation = add_proximity_noise(k_prox, proximity(index, pose_i, scene, p), p)
    new, row = transition(ctrl_i, perceived, decision_draw(k_u), knobs, step, p)
    u_fail = jax.random.uniform(jax.random.fold_in(key_i, FAILURE_STREAM))
    new, row = fail(ctrl_i, new, row, u_fail, knobs, p)
    wheels = wheel_speeds(behaviour(new, perceived, activation, knobs, p))
    return new, row, jnp.where(new.failed, 0.0, wheels)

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


def initial_carry(mjx_model, pose0, ctrl0, obstacles=None, prey_state=None) -> Carry:
  n = pose0.shape[0]
  zero = jnp.asarray(0, jnp.int32)
  obstacles = jnp.zeros((0, 2), pose0.dtype) if obstacles is None else obstacles
  prey_state = prey.fixed(prey.PARKING, False) if prey_state is None else prey_state
  return Carry(data=world.initial_data(mjx_model, pose0), ctrl=ctrl0,
               obstacles=obstacles.astype(pose0.dtype), prey=prey_state,
               success_step=jnp.asarray(-1, jnp.int32),
               min_gap=jnp.asarray(jnp.inf, pose0.dtype), nan=jnp.asarray(False),
               connected=jnp.zeros(n, bool), state_steps=jnp.zeros(N_STATES, jnp.int32),
               lit_steps=zero, connected_steps=zero, link_breaks=zero,
               transitions=jnp.zeros(len(Cond), jnp.int32), longest=zero,
               needed_step=jnp.asarray(-1, jnp.int32), chains_steps=zero, chains_started=zero,
               reached=jnp.zeros(metrics.N_DIRECTIONS, bool))


def chain_tallies(carry: Carry, ctrl: Controller, truth: Objects, pose, t, w: World) -> tuple:
  """The chain diagnostics of ``carry`` updated with step ``t``'s view (the controller, its
  noise-free perception and the poses before the step acts): (connected (n,), fields)."""
  depth = metrics.chain_depth(ctrl, truth)
  longest = depth.max()
  needed = w.members_needed()
  needed_step = carry.needed_step
  reached = carry.reached
  if needed is not None:
    needed_step = jnp.where((needed_step < 0) & (longest >= needed), t, needed_step)
    ring = metrics.prey_ring(prey_radius(w), jnp.asarray(world.nest_position(), pose.dtype))
    reached = reached | metrics.directions_in_view(depth > 0, pose[:, :2], ring, w.params)
  return depth > 0, dict(longest=jnp.maximum(carry.longest, longest), needed_step=needed_step,
                         reached=reached,
                         chains_steps=carry.chains_steps + metrics.n_chains(ctrl, truth))


def step(carry: Carry, t, mjx_model, run_key, knobs: Knobs, w: World, record: bool,
         place_key=None):
  """One control step of one trial: perceive, transition, behave, actuate, integrate, and where
  the prey comes and goes (``Setup.dynamic_prey``; ``place_key`` the trial's placement key)
  its schedule; returns (next carry, Trace of the step or None)."""
  data, ctrl = carry.data, carry.ctrl
  pose = world.pose(data)
  dynamic = w.setup.dynamic_prey
  scene = make_scene(pose, ctrl, w, carry.obstacles, carry.prey if dynamic else None)
  truth = observe(pose, scene, w)
  connected, tallies = chain_tallies(carry, ctrl, truth, pose, t, w)
  prey_state = carry.prey
  if w.setup.has_prey:
    sees = metrics.sees_prey(connected, truth)
    reached = sees & (carry.success_step < 0)
    success_step = jnp.where(reached, t, carry.success_step)
    if dynamic:
      prey_state = prey.leave(prey.seen(prey_state, sees, t), t, w.params)
  else:
    success_step = carry.success_step
  new_ctrl, rows, wheels = control(ctrl, pose, truth, scene, jax.random.fold_in(run_key, t),
                                   knobs, t, w)
  placed = world.with_obstacles(mjx_model, carry.obstacles,
                                carry.prey.centre if dynamic else None)
  data, gap = world.physics_step(placed, data, wheels, w.params, w.physics)
  if dynamic:
    prey_state = prey.appear(prey_state, prey.key_at(place_key, t), t + 1, prey_radius(w),
                             world.pose(data)[:, :2], carry.obstacles, w.params)
  nan = carry.nan | jnp.isnan(data.qpos).any() | jnp.isnan(data.qvel).any()
  is_lit = lit(ctrl)
  changed = (new_ctrl.state != ctrl.state) | (new_ctrl.positioned != ctrl.positioned)
  fired_cond = jnp.where(changed & (rows >= 0), jnp.asarray(TABLE_COND)[rows], -1)
  heads = new_ctrl.positioned & ~ctrl.positioned & (new_ctrl.anchor == w.n_robots)
  new = Carry(
      data=data, ctrl=new_ctrl, obstacles=carry.obstacles, prey=prey_state,
      success_step=success_step,
      min_gap=jnp.minimum(carry.min_gap, gap), nan=nan, connected=connected,
      state_steps=carry.state_steps + (ctrl.state[:, None] == jnp.arange(N_STATES)).sum(0),
      lit_steps=carry.lit_steps + is_lit.sum(),
      connected_steps=carry.connected_steps + connected.sum(),
      link_breaks=carry.link_breaks + (carry.connected & ~connected & is_lit).sum(),
      transitions=carry.transitions + (fired_cond[:, None] == jnp.arange(len(Cond))).sum(0),
      chains_started=carry.chains_started + heads.sum(), **tallies)
  shown = jnp.where(scene.present[w.n_robots + 1], scene.centre[w.n_robots + 1], jnp.nan)
  trace = Trace(pose=pose, ctrl=ctrl, row=rows, wheels=wheels, min_gap=gap,
                seen=truth.seen, connected=connected, prey=shown) if record else None
  return new, trace


def prey_radius(w: World) -> float:
  """The prey's distance from the nest's centre (``Setup.prey_centre``)."""
  return float(np.hypot(*w.setup.prey_centre(w.params)))


def obstacle_field(seed, w: World) -> tuple:
  """(centres (n_obstacles, 2), failed) of the obstacles a trial of ``seed`` draws
  (``arena.place_obstacles`` from its placement key)."""
  return arena.place_obstacles(streams(seed)[0], w.n_robots, w.setup.n_obstacles,
                               w.static_centres()[1], w.params)


def begin(mjx_model, seed, w: World, start: Optional[tuple] = None) -> tuple:
  """(carry before the first step, placement failed) of one trial: the random placement and
  all-forward-explorer start, or ``start`` = (pose (n, 3), Controller) for scripted scenarios,
  and the trial's obstacles (``arena.place_obstacles``) and its first prey where it comes and
  goes (``prey.appear``); ``start`` may add both, as (n_obstacles, 2) centres and the prey's
  centre (2,) or None."""
  place_key, _ = streams(seed)
  if start is None or len(start) < 3:
    obstacles, obstacles_failed = obstacle_field(seed, w)
  else:
    obstacles, obstacles_failed = jnp.asarray(start[2]), jnp.asarray(False)
  if start is None:
    pose0, placement_failed = place_robots(place_key, w)
    ctrl0 = initial_controller(w.n_robots)
  else:
    pose0, ctrl0, placement_failed = jnp.asarray(start[0]), start[1], jnp.asarray(False)
  prey_state = prey.fixed(w.static_centres()[1], w.setup.has_prey)
  if w.setup.dynamic_prey and start is not None and len(start) > 3 and start[3] is not None:
    prey_state = prey.fixed(start[3], True)
  elif w.setup.dynamic_prey:
    prey_state = prey.appear(prey.fixed(prey.PARKING, False), prey.key_at(place_key, -1), 0,
                             prey_radius(w), pose0[:, :2], obstacles, w.params)
  return (initial_carry(mjx_model, pose0, ctrl0, obstacles, prey_state),
          placement_failed | obstacles_failed)


def advance(carry: Carry, t0, mjx_model, seed, knobs: Knobs, w: World, n_steps: int,
            record: bool = False) -> tuple:
  """(carry, Trace or None) after control steps t0 .. t0 + n_steps - 1 of one trial: a trial run
  in segments passes the carry from one to the next and gets the steps of one scan."""
  place_key, run_key = streams(seed)

  def scan_step(carry, t):
    return step(carry, t, mjx_model, run_key, knobs, w, record, place_key)

  return jax.lax.scan(scan_step, carry, t0 + jnp.arange(n_steps, dtype=jnp.int32))


def finish(carry: Carry, placement_failed, w: World, n_steps: int):
  """The metrics.Outcome of a trial of ``n_steps`` steps from its final carry."""
  pose = world.pose(carry.data)
  dynamic = w.setup.dynamic_prey
  truth = observe(pose, make_scene(pose, carry.ctrl, w, carry.obstacles,
                                   carry.prey if dynamic else None), w)
  # The final state counts as success does, for the longest chain and the directions; the
  # needed chain's time keeps the horizon for "not before the end".
  tallies = chain_tallies(carry, carry.ctrl, truth, pose, n_steps, w)[1]
  carry = carry._replace(longest=tallies["longest"], reached=tallies["reached"])
  nest_centre = jnp.asarray(world.nest_position(), pose.dtype)
  return metrics.outcome(carry, pose, truth, n_steps, w.setup.has_prey, nest_centre,
                         placement_failed, w.params.t_control, dynamic)


def rollout(mjx_model, seed, knobs: Knobs, w: World, n_steps: int, record: bool = False,
            start: Optional[tuple] = None):
  """Simulates one trial for ``n_steps`` control steps. Returns (metrics.Outcome, Trace or None).

  ``knobs``: the trial's probabilities, strategy terms and model codes (scalars).
  ``start``: optional (pose (n, 3), Controller) replacing the random placement and the all-
  forward-explorer start, for scripted scenarios; the seed still drives every random draw.
  """
  carry, placement_failed = begin(mjx_model, seed, w, start)
  end, trace = advance(carry, jnp.int32(0), mjx_model, seed, knobs, w, n_steps, record)
  return finish(end, placement_failed, w, n_steps), trace
