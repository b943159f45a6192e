"""A plain NumPy + MuJoCo C implementation of the same model, robot by robot, for checking the
JAX path and for measuring what a CPU implementation achieves. See ``numpy_sim``."""

from swarmjax.reference.numpy_sim import ReferenceTrial, run_reference_batch

__all__ = ["ReferenceTrial", "run_reference_batch"]
