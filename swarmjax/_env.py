"""Process environment that must be set before JAX initialises its backends.

On a 2-core CPU, jax 0.10's concurrency-optimised CPU scheduler can deadlock on MJX rollouts
with batches of 64 or more trials. The flag below turns it off; it only concerns the CPU backend
and is appended to (never replaces) whatever ``XLA_FLAGS`` the user already set.
"""

import os

_CPU_SCHEDULER_FLAG = "--xla_cpu_enable_concurrency_optimized_scheduler"


def configure_xla_flags() -> None:
  flags = os.environ.get("XLA_FLAGS", "")
  if _CPU_SCHEDULER_FLAG not in flags:
    os.environ["XLA_FLAGS"] = f"{flags} {_CPU_SCHEDULER_FLAG}=false".strip()


configure_xla_flags()
