"""swarmjax: batched simulation of the Nouyan (2004) chain-formation swarm in JAX + MJX.

Layers (tests/test_imports.py enforces them): ``swarmjax.sim`` the traced simulation, which
imports no other layer; ``swarmjax.runs`` designs, storage and the chunk runner;
``swarmjax.calibration`` the model scored against the thesis; ``swarmjax.analysis`` summaries,
checks, reports and figures; ``swarmjax.cli`` the command line.

The names below load their modules on first use, so that ``swarmjax --help`` and
``--version`` answer without starting JAX.
"""

import importlib

from swarmjax import _env  # noqa: F401  (sets XLA flags before JAX starts)
from swarmjax.sim.model import STRATEGIES, Model
from swarmjax.sim.params import GRID_PROBABILITIES, Params
from swarmjax.sim.physics import MAX_OVERLAP_M, Physics
from swarmjax.sim.setup import Setup

__version__ = "0.1.0"  # the one place it is set (pyproject.toml reads it)
_LAZY = {"compiled_batch": "sim.batch", "outcome_frame": "runs.frames", "run_batch": "sim.batch",
         "run_scenario": "sim.batch", "Colour": "sim.codes", "State": "sim.codes",
         "Outcome": "sim.metrics", "Trace": "sim.trial"}
__all__ = ["GRID_PROBABILITIES", "MAX_OVERLAP_M", "STRATEGIES", "Model", "Params", "Physics",
           "Setup", "__version__", *_LAZY]


def __getattr__(name):
  if name in _LAZY:
    return getattr(importlib.import_module(f"swarmjax.{_LAZY[name]}"), name)
  raise AttributeError(f"module 'swarmjax' has no attribute {name!r}")
