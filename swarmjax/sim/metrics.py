"""Per-trial performance measures (docs/model.md, section 8), computed from the noise-free camera.

The experimenter's view: which robots really see which (occlusion included), with true colours
and no distance noise. A chain-member is *connected* when a path of perceived links reaches the
nest, a link being a lit member that perceives a lit member of its previous colour (or, for
blue, the nest).
"""

from typing import NamedTuple, Optional

import jax
import jax.numpy as jnp

from swarmjax.sim.codes import N_STATES, Colour, predecessor
from swarmjax.sim.controller import Controller, led_colour, lit
from swarmjax.sim.perception import Objects


def chain_depth(ctrl: Controller, objects: Objects):
  """(n,) int: fewest links from each lit chain-member to the nest (1 for a blue that sees it),
  0 for members not connected. ``objects`` is the swarm's noise-free view (n, n_obj)."""
  n = ctrl.state.shape[0]
  is_lit = lit(ctrl)
  colour = led_colour(ctrl)
  nest_index = n
  root = is_lit & (colour == Colour.BLUE) & objects.seen[:, nest_index]
  robots_seen = objects.seen[:, :n] & (objects.colour[:, :n] == predecessor(colour)[:, None])
  link = is_lit[:, None] & is_lit[None, :] & robots_seen  # (n, n): i links to j

  def grow(_, depth):
    reach = link & (depth[None, :] > 0)
    longer = 1 + jnp.max(jnp.where(reach, depth[None, :], 0), axis=1)
    return jnp.where((depth == 0) & reach.any(1), longer, depth)

  return jax.lax.fori_loop(0, n - 1, grow, root.astype(jnp.int32))


def connected_members(ctrl: Controller, objects: Objects):
  """(n,) bool: lit chain-members linked to the nest."""
  return chain_depth(ctrl, objects) > 0


def n_chains(ctrl: Controller, objects: Objects):
  """Blue chain-members that perceive the nest."""
  n = ctrl.state.shape[0]
  return (lit(ctrl) & (led_colour(ctrl) == Colour.BLUE) & objects.seen[:, n]).sum()


def farthest(mask, centre, nest_centre):
  """Largest centre distance from the nest to a robot within ``mask`` (n,) (0 when none)."""
  dist = jnp.linalg.norm(centre - nest_centre, axis=-1)
  return jnp.max(jnp.where(mask, dist, 0.0))


def max_distance(ctrl: Controller, objects: Objects, centre, nest_centre):
  """Largest centre distance from the nest to a connected chain-member (0 when none)."""
  return farthest(connected_members(ctrl, objects), centre, nest_centre)


def sees_prey(connected, objects: Objects):
  """Some connected chain-member (mask (n,)) perceives the prey."""
  n = connected.shape[0]
  return (connected & objects.seen[:, n + 1]).any()


# Positions round the nest at the prey's distance where a prey could lie: ``directions_reached``
# counts those a connected member came within camera range of.
N_DIRECTIONS = 36


def prey_ring(radius: float, nest_centre):
  """(N_DIRECTIONS, 2): points ``radius`` from the nest's centre, every 10 degrees from the
  positive x axis (where the thesis's prey lies)."""
  angle = jnp.arange(N_DIRECTIONS) * (2 * jnp.pi / N_DIRECTIONS)
  return nest_centre + radius * jnp.stack([jnp.cos(angle), jnp.sin(angle)], -1)


def directions_in_view(connected, centre, ring, params):
  """(N_DIRECTIONS,) bool: a prey at each point of ``ring`` would lie within the camera's range
  of some connected member (mask (n,), centres (n, 2)): its rim within ``d_camera`` of the
  member's centre, occlusion aside."""
  d2 = jnp.sum((centre[:, None] - ring[None]) ** 2, axis=-1)
  return (connected[:, None] & (d2 <= (params.d_camera + params.r_prey) ** 2)).any(0)


def members_needed(prey_distance, params) -> Optional[int]:
  """The fewest aligned members whose reach from the nest's rim (``Params.prey_distance``, the
  formula's rim-to-rim span) spans ``prey_distance`` (m, as ``Params.prey_distance_between``
  measures it; None without a prey) to the prey's rim: n for the thesis's n-member distances
  between rims."""
  if prey_distance is None:
    return None
  span = prey_distance - (params.r_nest + params.r_prey
                          if params.prey_distance_between == "centres" else 0.0)
  n = 1
  while params.prey_distance(n) < span - 1e-9:
    n += 1
  return n


def goal_reached(ctrl: Controller, objects: Objects):
  """Some connected chain-member perceives the prey."""
  return sees_prey(connected_members(ctrl, objects), objects)


class Outcome(NamedTuple):
  """Per-trial results (scalars unless said), at the end unless said otherwise.

  chain_length: members of the longest connected chain; max_distance: nest centre to the
  farthest connected member (m), max_distance_any: to the farthest lit member, connected or not;
  completion_time: first time (s) a connected member saw the prey, the horizon when never;
  prey_found: prey connected to the nest (the thesis's prey: 1 on success; swarmjax.sim.prey);
  prey_wait: mean time (s) from a found prey's appearance to its connection (NaN: none found);
  max_penetration: deepest overlap of two bodies over the whole trial (m); state_counts
  (N_STATES,): robots per state at the end. Diagnostics over the whole trial: state_time
  (N_STATES,) fraction of robot-time spent in each state; lit_mean, connected_mean: lit and
  connected members, averaged over the steps; link_breaks: times a connected member lost its
  connection while staying lit; transitions (len(Cond),): state changes by the condition that
  fired them; chain_length_max: members of the longest connected chain at any step;
  needed_chain_time: first time (s) a connected chain had the members the prey's distance needs
  (``members_needed``), the horizon when not before the end (NaN without a prey); chains_mean:
  chains (``n_chains``) averaged over the steps; chains_started: times a robot took its place as a
  chain's first member; directions_reached: share of the N_DIRECTIONS points round the nest at
  the prey's distance that some connected member had within camera range at some step
  (``directions_in_view``; NaN without a prey).
  """

  n_chains: jax.Array
  max_distance: jax.Array
  chain_length: jax.Array
  success: jax.Array
  completion_time: jax.Array
  prey_found: jax.Array
  prey_wait: jax.Array
  max_penetration: jax.Array
  nan: jax.Array
  placement_failed: jax.Array
  state_counts: jax.Array
  max_distance_any: jax.Array
  n_lit: jax.Array
  n_connected: jax.Array
  state_time: jax.Array
  lit_mean: jax.Array
  connected_mean: jax.Array
  link_breaks: jax.Array
  transitions: jax.Array
  chain_length_max: jax.Array
  needed_chain_time: jax.Array
  chains_mean: jax.Array
  chains_started: jax.Array
  directions_reached: jax.Array


def outcome(end, pose, truth: Objects, n_steps: int, has_prey: bool, nest_centre,
            placement_failed, t_control: float, dynamic_prey: bool = False) -> Outcome:
  """A trial's Outcome from the rollout's final carry ``end`` (trial.Carry: the controller and
  the counters kept over the steps), the final pose (n, 3) and the noise-free perception there;
  ``dynamic_prey``: the prey came and went (``end.prey`` counts the prey found)."""
  ctrl = end.ctrl
  depth = chain_depth(ctrl, truth)
  connected = depth > 0
  success_step = end.success_step
  if has_prey:
    reached = sees_prey(connected, truth) & (success_step < 0)
    success_step = jnp.where(reached, n_steps, success_step)
  success = success_step >= 0
  completion_time = jnp.where(success, success_step, n_steps) * t_control
  if dynamic_prey:
    prey = end.prey
    last = sees_prey(connected, truth) & prey.present & ~prey.counted
    found = prey.found + last
    waited = (prey.wait + jnp.where(last, n_steps - prey.since, 0)) * t_control
    prey_wait = jnp.where(found > 0, waited / jnp.maximum(found, 1), jnp.nan)
  else:  # the thesis's prey: found once, at the completion time
    found, prey_wait = success.astype(jnp.int32), jnp.where(success, completion_time, jnp.nan)
  robot_steps = n_steps * ctrl.state.shape[0]
  lit_members = lit(ctrl)
  needed_time = jnp.where(end.needed_step >= 0, end.needed_step, n_steps) * t_control
  no_prey = jnp.asarray(jnp.nan, completion_time.dtype)
  return Outcome(
      n_chains=n_chains(ctrl, truth).astype(jnp.int32),
      max_distance=farthest(connected, pose[:, :2], nest_centre),
      chain_length=depth.max(),
      success=success,
      completion_time=completion_time,
      prey_found=found.astype(jnp.int32),
      prey_wait=prey_wait.astype(completion_time.dtype),
      max_penetration=jnp.maximum(-end.min_gap, 0.0),
      nan=end.nan,
      placement_failed=placement_failed,
      state_counts=(ctrl.state[:, None] == jnp.arange(N_STATES)[None]).sum(0).astype(jnp.int32),
      max_distance_any=farthest(lit_members, pose[:, :2], nest_centre),
      n_lit=lit_members.sum().astype(jnp.int32),
      n_connected=connected.sum().astype(jnp.int32),
      state_time=end.state_steps / robot_steps,
      lit_mean=end.lit_steps / n_steps,
      connected_mean=end.connected_steps / n_steps,
      link_breaks=end.link_breaks,
      transitions=end.transitions,
      chain_length_max=end.longest,
      needed_chain_time=needed_time.astype(completion_time.dtype) if has_prey else no_prey,
      chains_mean=end.chains_steps / n_steps,
      chains_started=end.chains_started,
      directions_reached=end.reached.mean().astype(completion_time.dtype) if has_prey
      else no_prey)
