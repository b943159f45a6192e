"""swarmjax: batched simulation of the Nouyan (2004) chain-formation swarm in JAX + MJX.

The names below load their modules on first use, so that ``swarmjax --help`` and
``--version`` answer without starting JAX.
"""

import importlib

from swarmjax import _env  # noqa: F401  (sets XLA flags before JAX starts)
from swarmjax.config import (GRID_PROBABILITIES, MAX_OVERLAP_M, STRATEGIES, Model, Params, Physics,
                             Setup)

__version__ = "0.1.0"
_LAZY = {"compiled_batch": "batch", "outcome_frame": "batch", "run_batch": "batch",
         "run_scenario": "batch", "Colour": "codes", "State": "codes", "Outcome": "metrics",
         "Trace": "trial"}
__all__ = ["GRID_PROBABILITIES", "MAX_OVERLAP_M", "STRATEGIES", "Model", "Params", "Physics", "Setup",
           "__version__", *_LAZY]


def __getattr__(name):
  if name in _LAZY:
    return getattr(importlib.import_module(f"swarmjax.{_LAZY[name]}"), name)
  raise AttributeError(f"module 'swarmjax' has no attribute {name!r}")
