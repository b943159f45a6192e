"""Shared runs. Compiling an MJX rollout takes ~15 s here, so each compiled batch is built once
per session and its results serve several tests."""

import functools
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
# Commands run in-process must not leave compiled programs in the user's cache
# (tests/test_cli.py checks the cache in a process of its own).
os.environ["SWARMJAX_NO_CACHE"] = "1"

import swarmjax as sj  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def _free_compiled_programs():
  """Frees the compiled programs of a test module after it: the suite's one process would
  otherwise hold every program it compiled (three a segmented batch) to its end."""
  yield
  import jax

  from swarmjax.runs import chunks
  chunks._EXECUTABLES.clear()
  jax.clear_caches()


def committed(folder: str) -> str:
  """``folder`` (a committed results folder), or a skip where it is absent (a checkout without
  the grids): for the tests marked ``data``."""
  if not os.path.isdir(folder):
    pytest.skip(f"{folder} is not in this checkout")
  return folder


# One batch per strategy: 5 robots, 3,000 steps. Trials 0-7 are the emergent-behaviour seeds at
# the pair; trials 8-15 spread over the grid to exercise every transition.
EMERGENT_PAIR = (0.01, 0.001)
N_EMERGENT = 8
VARIED_PAIRS = [(1.0, 1.0), (1.0, 0.01), (0.5, 0.5), (0.1, 0.1), (0.05, 1.0), (0.2, 0.002),
                (0.02, 0.2), (0.002, 0.05)]
SWARM_STEPS = 3000


def swarm_inputs():
  """(seeds, p_expl_chain, p_chain_expl), 16 trials."""
  seeds = np.concatenate([np.arange(N_EMERGENT), 100 + np.arange(len(VARIED_PAIRS))])
  pairs = np.array([EMERGENT_PAIR] * N_EMERGENT + VARIED_PAIRS)
  return seeds, pairs[:, 0], pairs[:, 1]


@functools.lru_cache(maxsize=None)
def swarm_run(strategy: str):
  """(setup, outcome, trace) of the 16-trial, 5-robot, 3,000-step batch of one strategy."""
  setup = sj.Setup(5, strategy)
  outcome, trace = sj.run_batch(setup, *swarm_inputs(), SWARM_STEPS, record=True)
  return setup, outcome, trace


NOISE_FREE_SEEDS = (0, 1, 2, 3)
NOISE_FREE_PAIRS = ((1.0, 0.01), (0.2, 0.05), (0.5, 0.002), (0.05, 0.5))
NOISE_FREE_STEPS = 600


@functools.lru_cache(maxsize=None)
def noise_free_run(strategy, seeds=NOISE_FREE_SEEDS, pairs=NOISE_FREE_PAIRS):
  """(outcome, trace) of a noise-free 4-trial, 5-robot, 600-step batch."""
  p = np.array(pairs)
  return sj.run_batch(sj.Setup(5, strategy), np.array(seeds), p[:, 0], p[:, 1], NOISE_FREE_STEPS,
                      params=sj.Params().noise_free(), record=True)
