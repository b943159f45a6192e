"""Hand-made, noise-free perceptions and scenes for unit tests."""

import jax
import jax.numpy as jnp
import numpy as np

from swarmjax.sim.codes import Colour, State
from swarmjax.sim.controller import Controller
from swarmjax.sim.knobs import as_jax, knobs, one
from swarmjax.sim.model import Model
from swarmjax.sim.perception import Objects

N_OBJ = 8  # room for six robots, the nest (index 6) and the prey (index 7)
NEST = N_OBJ - 2
PREY = N_OBJ - 1


def objects(*entries) -> Objects:
  """Objects of one observer from (index, colour, dist, bearing) entries; the rest unseen."""
  seen = np.zeros(N_OBJ, bool)
  dist = np.full(N_OBJ, np.inf, np.float32)
  bearing = np.zeros(N_OBJ, np.float32)
  colour = np.full(N_OBJ, Colour.NONE, np.int32)
  for index, c, d, b in entries:
    seen[index], dist[index], bearing[index], colour[index] = True, d, b, c
  return Objects(seen=jnp.asarray(seen), dist=jnp.asarray(dist), bearing=jnp.asarray(bearing),
                 colour=jnp.asarray(colour))


def robot(state=State.FORWARD_EXPLORER, colour=Colour.NONE, positioned=False,
          saved=State.FORWARD_EXPLORER) -> Controller:
  """Registers of one robot (scalars)."""
  return Controller(state=jnp.int32(state), colour=jnp.int32(colour),
                    positioned=jnp.bool_(positioned), saved=jnp.int32(saved),
                    anchor=jnp.int32(-1), join_step=jnp.int32(-1))


def swarm(*robots: Controller) -> Controller:
  """Stacks single-robot registers into a swarm's (n,) arrays."""
  return jax.tree_util.tree_map(lambda *fields: jnp.stack(fields), *robots)


def member(colour, state=State.CHAIN_LAST) -> Controller:
  """A positioned (lit) chain-member; with a non-chain ``state``, an unlit robot."""
  return robot(state=state, colour=colour, positioned=state in (State.CHAIN_LAST,
                                                                 State.CHAIN_NOT_LAST))


def knob(p_ec=0.1, p_ce=0.1, strategy="aligning", failure_rate=0.0, **model):
  """One trial's knobs: the probabilities, a strategy, a failure rate and Model readings
  (defaults otherwise)."""
  return as_jax(one(knobs(strategy, Model(**model), [p_ec], [p_ce], [failure_rate]), 0))
