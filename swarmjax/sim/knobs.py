"""Per-trial values that the compiled program takes as arrays: the two swept probabilities, the
strategy's behaviour terms and the codes of the model's open readings (``config.Model``).

Neither the strategy nor a ``Model`` shapes the traced program: ``knobs`` turns them and the
probabilities into a ``Knobs`` pytree of arrays, so one compiled program serves every strategy,
every reading and the whole probability grid (a calibration batch mixes them all).
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from swarmjax.sim.model import CHOICES, MEMBER_TERMS, STRATEGY_TERMS, Model


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Knobs:
  """What the compiled program takes per trial: () each for one trial, a leading (B,) axis in a
  batch.

  p_expl_chain, p_chain_expl: float32; failure_rate: float32, robot failures per robot and
  second (0: none); terms: (len(MEMBER_TERMS),) float32 strategy multipliers; readings:
  (len(CHOICES),) int32, the code of each open reading of ``Model`` (its index in config's tuple
  of choices), in CHOICES order. A new reading is a new CHOICES entry
  and a Model field; nothing here changes.
  """

  p_expl_chain: jax.Array
  p_chain_expl: jax.Array
  failure_rate: jax.Array
  terms: jax.Array
  readings: jax.Array

  def code(self, name: str):
    """The int32 code of reading ``name`` (the index of the chosen value in CHOICES[name])."""
    return self.readings[..., READING_NAMES.index(name)]

  def reads(self, name: str, value: str):
    """True where reading ``name`` is ``value``."""
    return self.code(name) == CHOICES[name].index(value)


READING_NAMES = tuple(CHOICES)


def knobs(strategy, model: Model, p_expl_chain, p_chain_expl, failure_rate=0.0) -> Knobs:
  """Knobs of a batch: one strategy name (or a sequence of names) and one Model (or a sequence
  of them) broadcast against the probabilities and failure rates (numpy arrays)."""
  p_ec = np.asarray(p_expl_chain, np.float32)
  p_ce = np.asarray(p_chain_expl, np.float32)
  rate = np.asarray(failure_rate, np.float32)
  shape = np.broadcast_shapes(p_ec.shape, p_ce.shape, rate.shape, np.shape(strategy),
                              np.shape(model))
  names = np.broadcast_to(np.asarray(strategy, object), shape)
  models = np.broadcast_to(np.asarray(model, object), shape)
  terms = np.array([[STRATEGY_TERMS[s][t] for t in MEMBER_TERMS] for s in names.ravel()],
                   np.float32).reshape(*shape, len(MEMBER_TERMS))

  readings = np.array([[CHOICES[name].index(getattr(m, name)) for name in READING_NAMES]
                       for m in models.ravel()], np.int32).reshape(*shape, len(READING_NAMES))
  return Knobs(p_expl_chain=np.broadcast_to(p_ec, shape).copy(),
               p_chain_expl=np.broadcast_to(p_ce, shape).copy(),
               failure_rate=np.broadcast_to(rate, shape).copy(), terms=terms, readings=readings)


def one(k: Knobs, i) -> Knobs:
  """Trial ``i`` of a batch of knobs."""
  return jax.tree_util.tree_map(lambda x: x[i], k)


def as_jax(k: Knobs) -> Knobs:
  return jax.tree_util.tree_map(jnp.asarray, k)
