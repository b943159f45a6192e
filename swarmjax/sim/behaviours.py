"""Motor schemas (thesis section 3.4.3), their per-state sums, and the wheel map (3.4.3.4).

Vectors are in the robot's frame (x ahead, y to the left). ``alpha`` is a bearing relative to the
heading, counter-clockwise positive.

Sign of *adjust distance*: the thesis writes ``(d_target - d) / d_camera * e(alpha)`` but says
in words that the vector points away from the member when ``d < d_target`` and towards it
otherwise. With ``alpha`` the bearing *to* the member (as eq. 3.6 and 3.7 need), only
``(d - d_target) / d_camera * e(alpha)`` does what the words say, so that is what we use.
"""

import jax.numpy as jnp

from swarmjax.sim.codes import Colour, State, successor
from swarmjax.sim.controller import Controller, closest, mode, neighbours
from swarmjax.sim.knobs import Knobs
from swarmjax.sim.model import MEMBER_TERMS
from swarmjax.sim.params import Params
from swarmjax.sim.perception import Objects

ADJUST, AVOID, ALIGN, MERGE, LEAD = (MEMBER_TERMS.index(t) for t in
                                     ("adjust", "avoid", "align", "merge", "lead"))


def unit(alpha):
  """(2,) unit vector at bearing ``alpha``."""
  return jnp.stack([jnp.cos(alpha), jnp.sin(alpha)], -1)


def adjust_distance(d, alpha, d_target, params: Params):
  """Attraction beyond ``d_target``, repulsion inside it (eq. 3.1, 3.5, 3.12; see module doc)."""
  return ((d - d_target) / params.d_camera)[..., None] * unit(alpha)


def move_perpendicular(alpha):
  """Unit vector at right angles to the member, so that the robot circles it clockwise (3.2)."""
  return jnp.stack([-jnp.sin(alpha), jnp.cos(alpha)], -1)


def avoid_collisions(activation, params: Params):
  """Repulsion from what the proximity sensors feel (eq. 3.3). activation: (n_proximity,)."""
  beta = jnp.arange(params.n_proximity) * (2 * jnp.pi / params.n_proximity)
  return -(activation[:, None] * unit(beta)).sum(0)


def adjust_angle(alpha_prev, alpha_next):
  """Towards the middle of the previous and next members (eq. 3.6)."""
  return unit(alpha_prev) + unit(alpha_next)


def merge(d, alpha, params: Params):
  """Attraction to a same-colour chain-member, stronger when closer (eq. 3.7)."""
  return ((params.d_camera - d) / params.d_camera) * unit(alpha)


def further_along(colour_a, colour_b):
  """True where ``colour_b`` comes after ``colour_a`` in nest -> blue -> green -> red -> blue."""
  return (colour_b == successor(colour_a)) | ((colour_a == Colour.NEST) & (colour_b != Colour.NEST))


def choose_member(member, objects: Objects, forward):
  """Index of the chain-member an explorer navigates by, and whether it has one (Fig. 3.7).
  member: (n_obj,) the perceived chain-members (``Neighbours.member``).

  Of the two closest perceived chain-members, a forward explorer takes the one further along the
  sequence, a backward explorer the other; with equal colours, the closer.
  """
  first, has_first = closest(member, objects)
  second, has_second = closest(member & (jnp.arange(member.shape[0]) != first), objects)
  ca, cb = objects.colour[first], objects.colour[second]
  b_further, a_further = further_along(ca, cb), further_along(cb, ca)
  pick_second = has_second & jnp.where(forward, b_further, a_further)
  return jnp.where(pick_second, second, first), has_first


def behaviour(ctrl: Controller, objects: Objects, activation, knobs: Knobs, params: Params):
  """Summed motor-schema vector (2,) of one robot in its (new) state; a positioned member sums
  the terms its strategy's row (``knobs.terms``, config.STRATEGY_TERMS) weights."""
  # Unseen objects carry dist = inf; park them at the camera range so masked terms stay finite.
  d = jnp.where(objects.seen, objects.dist, params.d_camera)
  alpha, colour = objects.bearing, objects.colour
  f_ac = params.g_ac * avoid_collisions(activation, params)

  # Explorers: circle the chosen chain-member at d_expl. A robot that gave up joining this step
  # may be an explorer without any member in view: it only avoids collisions until it is lost.
  nb = neighbours(ctrl.colour, objects)
  forward = ctrl.state == State.FORWARD_EXPLORER
  chosen, has_member = choose_member(nb.member, objects, forward)
  f_explorer = jnp.where(
      has_member,
      params.g_ad * adjust_distance(d[chosen], alpha[chosen], params.d_expl, params)
      + params.g_mp * move_perpendicular(alpha[chosen]), 0.0) + f_ac

  # Chain-members and joiners: relative to the closest previous/next/same-colour members.
  prev, has_prev = nb.prev, nb.has_prev
  beyond = (jnp.cos(alpha - alpha[prev]) < 0) | ~knobs.reads("align_next", "beyond")
  nxt, has_next = closest(nb.next & beyond, objects)
  aligns = has_next & ~(knobs.reads("head_align", "never") & (colour[prev] == Colour.NEST))
  same, has_same = closest(nb.same, objects)
  f_ad_prev = params.g_ad * adjust_distance(d[prev], alpha[prev], params.d_chain, params)
  f_joining = f_ad_prev + f_ac + jnp.where(knobs.reads("joiner_motion", "circling"),
                                           params.g_mp * move_perpendicular(alpha[prev]), 0.0)
  terms = knobs.terms
  sees_explorer = (objects.seen & (colour == Colour.EXPLORER)).any()
  leads = (ctrl.state == State.CHAIN_LAST) & ~sees_explorer
  f_member = (terms[ADJUST] * f_ad_prev + terms[AVOID] * f_ac
              + jnp.where(aligns,
                          terms[ALIGN] * params.g_al * adjust_angle(alpha[prev], alpha[nxt]), 0.0)
              + jnp.where(has_same,
                          terms[MERGE] * params.g_me * merge(d[same], alpha[same], params), 0.0)
              + jnp.where(leads, terms[LEAD] * params.g_mp_last * move_perpendicular(alpha[prev]),
                          0.0))
  f_member = jnp.where(has_prev, f_member, 0.0)  # no reference point: stand still

  # Lost near other robots: keep d_lost from each of them.
  robot = nb.robot
  f_lost = params.g_ad * jnp.where(
      robot[:, None], adjust_distance(jnp.where(robot, d, 0.0), alpha, params.d_lost, params),
      0.0).sum(0) + f_ac

  by_mode = jnp.stack([f_explorer, f_explorer, f_joining, f_member, f_member, f_lost,
                       jnp.zeros(2)])
  return by_mode[mode(ctrl)]


def wheel_speeds(force):
  """(left, right) wheel speeds in [-1, 1] from a desired-motion vector (2,) (thesis 3.4.3.4).

  Targets ahead are approached driving forwards, targets behind driving backwards; the speed is
  ``min(|F|, 1)``.
  """
  magnitude = jnp.minimum(jnp.hypot(force[0], force[1]), 1.0)
  a = jnp.mod(jnp.arctan2(force[1], force[0]), 2 * jnp.pi)
  c = jnp.cos(2 * a)
  quadrant = jnp.clip(jnp.floor(a / (jnp.pi / 2)).astype(jnp.int32), 0, 3)
  # cos(2a - pi) == -cos(2a)
  left = jnp.stack([c, -c, -1.0, 1.0])[quadrant]
  right = jnp.stack([1.0, -1.0, -c, c])[quadrant]
  return magnitude * jnp.stack([left, right])
