"""swarmjax: batched simulation of the Nouyan (2004) chain-formation swarm in JAX + MJX."""

from swarmjax import _env  # noqa: F401  (sets XLA flags before JAX starts)
from swarmjax.batch import compiled_batch, outcome_frame, run_batch, run_scenario
from swarmjax.codes import Colour, State
from swarmjax.config import GRID_PROBABILITIES, STRATEGIES, Params, Physics, Setup
from swarmjax.trial import Outcome, Trace

__version__ = "0.1.0"
__all__ = ["Colour", "GRID_PROBABILITIES", "Outcome", "Params", "Physics", "STRATEGIES", "Setup",
           "State", "Trace", "compiled_batch", "outcome_frame", "run_batch", "run_scenario",
           "__version__"]
