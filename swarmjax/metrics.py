"""Per-trial performance measures (docs/model.md, section 8), computed from the noise-free camera.

The experimenter's view: which robots really see which (occlusion included), with true colours
and no distance noise. A chain-member is *connected* when a path of perceived links reaches the
nest, a link being a lit member that perceives a lit member of its previous colour (or, for
blue, the nest).
"""

import jax
import jax.numpy as jnp

from swarmjax.codes import Colour, predecessor
from swarmjax.controller import Controller, led_colour, lit
from swarmjax.perception import Objects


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


def goal_reached(ctrl: Controller, objects: Objects):
  """Some connected chain-member perceives the prey."""
  return sees_prey(connected_members(ctrl, objects), objects)
