"""Per-trial performance measures (SPEC section 8), computed from the noise-free camera.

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


def connected_members(ctrl: Controller, objects: Objects):
  """(n,) bool: lit chain-members linked to the nest. ``objects`` is the swarm's (n, n_obj)."""
  n = ctrl.state.shape[0]
  is_lit = lit(ctrl)
  colour = led_colour(ctrl)
  nest_index = n
  root = is_lit & (colour == Colour.BLUE) & objects.seen[:, nest_index]
  robots_seen = objects.seen[:, :n] & (objects.colour[:, :n] == predecessor(colour)[:, None])
  link = is_lit[:, None] & is_lit[None, :] & robots_seen  # (n, n): i links to j

  def grow(_, connected):
    return root | (link & connected[None, :]).any(1)

  return jax.lax.fori_loop(0, n, grow, root)


def n_chains(ctrl: Controller, objects: Objects):
  """Blue chain-members that perceive the nest."""
  n = ctrl.state.shape[0]
  return (lit(ctrl) & (led_colour(ctrl) == Colour.BLUE) & objects.seen[:, n]).sum()


def max_distance(ctrl: Controller, objects: Objects, centre, nest_centre):
  """Largest centre distance from the nest to a connected chain-member (0 when none)."""
  dist = jnp.linalg.norm(centre - nest_centre, axis=-1)
  return jnp.max(jnp.where(connected_members(ctrl, objects), dist, 0.0))


def goal_reached(ctrl: Controller, objects: Objects):
  """Some connected chain-member perceives the prey."""
  n = ctrl.state.shape[0]
  return (connected_members(ctrl, objects) & objects.seen[:, n + 1]).any()
