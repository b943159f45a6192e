"""Prey that comes and goes (beyond the thesis; ``Setup.dynamic_prey``): one prey at a time, at
the setup's prey distance from the nest and a bearing drawn when it appears.

A prey leaves once a connected chain-member has perceived it for ``Params.prey_hold_s`` in all
(the chain that reached it holds while it is there, as the controller's leave rule keeps a
member that sees the prey), or ``Params.prey_timeout_s`` after it appeared, found or not; the next
appears at the following step. A prey appears only where it clears every robot and obstacle by
``PREY_CLEARANCE``: of ``PREY_CANDIDATES`` bearings drawn from the trial's seed and the step, the
first that does; where none does, the prey stays away and the draw is tried again next step.
The measures are the prey connected to the nest (found) and the time from each found prey's
appearance to its first connection.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from swarmjax.sim.params import Params

PREY_STREAM = 0x0F0D  # folded into a trial's placement key for its prey's bearings
PREY_CANDIDATES = 16  # bearings drawn for each try of an appearance
PREY_CLEARANCE = 0.05  # m between a new prey and any robot or obstacle
PARKING = (2e3, 0.0)  # where the scene holds an absent prey (beyond every camera and contact)


class PreyState(NamedTuple):
  """The prey of one trial (all scalars but ``centre`` (2,)): where it is, whether it is there,
  the step it appeared, the steps a connected member has perceived it so far, whether it has
  been found; the prey found in the trial and the steps they waited to be found, in all."""

  centre: jax.Array
  present: jax.Array
  since: jax.Array
  held: jax.Array
  counted: jax.Array
  found: jax.Array
  wait: jax.Array


def fixed(centre, present: bool) -> PreyState:
  """The state of the thesis's prey, which never moves (``centre`` (2,))."""
  zero = jnp.asarray(0, jnp.int32)
  return PreyState(centre=jnp.asarray(centre, jnp.float32), present=jnp.asarray(present),
                   since=zero, held=zero, counted=jnp.asarray(False), found=zero, wait=zero)


def draw(key, radius: float, robots_xy, obstacles, params: Params) -> tuple:
  """(centre (2,), ok) of a prey appearing ``radius`` from the nest's centre at the first of
  ``PREY_CANDIDATES`` bearings drawn from ``key`` that clears the robots (n, 2) and the
  obstacles (k, 2); ``ok`` False where none does."""
  angle = 2 * jnp.pi * jax.random.uniform(key, (PREY_CANDIDATES,))
  cand = radius * jnp.stack([jnp.cos(angle), jnp.sin(angle)], -1)
  ok = jnp.all(jnp.linalg.norm(cand[:, None] - robots_xy[None], axis=-1)
               >= params.r_prey + params.r_sbot + PREY_CLEARANCE, axis=-1)
  if obstacles.shape[0]:
    ok &= jnp.all(jnp.linalg.norm(cand[:, None] - obstacles[None], axis=-1)
                  >= params.r_prey + params.r_obstacle + PREY_CLEARANCE, axis=-1)
  return cand[jnp.argmax(ok)], ok.any()


def appear(state: PreyState, key, t, radius: float, robots_xy, obstacles,
           params: Params) -> PreyState:
  """``state`` with a new prey from step ``t`` on where none is there and the draw finds room."""
  centre, ok = draw(key, radius, robots_xy, obstacles, params)
  new = (~state.present) & ok
  return state._replace(centre=jnp.where(new, centre, state.centre),
                        present=state.present | new, since=jnp.where(new, t, state.since),
                        held=jnp.where(new, 0, state.held),
                        counted=jnp.where(new, False, state.counted))


def seen(state: PreyState, reached, t) -> PreyState:
  """``state`` after step ``t``'s perception: ``reached`` (a connected member perceives the
  prey) finds it the first time and adds to its hold."""
  reached = reached & state.present
  first = reached & ~state.counted
  return state._replace(held=state.held + reached, counted=state.counted | reached,
                        found=state.found + first,
                        wait=state.wait + jnp.where(first, t - state.since, 0))


def leave(state: PreyState, t, params: Params) -> PreyState:
  """``state`` with the prey gone after step ``t`` where it has been held ``prey_hold_s`` or has
  been there ``prey_timeout_s``."""
  hold = int(round(params.prey_hold_s / params.t_control))
  timeout = int(round(params.prey_timeout_s / params.t_control))
  gone = state.present & ((state.held >= hold) | (t + 1 - state.since >= timeout))
  return state._replace(present=state.present & ~gone,
                        centre=jnp.where(gone, jnp.asarray(PARKING, state.centre.dtype),
                                         state.centre))


def key_at(place_key, t):
  """The key of the appearance draws at step ``t`` (``t = -1``: before the first step)."""
  return jax.random.fold_in(jax.random.fold_in(place_key, PREY_STREAM), t + 1)
