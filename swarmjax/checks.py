"""Checks of inputs before any compute, shared by every layer."""

def check_probabilities(name: str, values) -> None:
  """Swept probabilities must lie in (0, 1]."""
  import numpy as np
  values = np.asarray(values, dtype=float)
  bad = values[~((values > 0) & (values <= 1))]
  require(bad.size == 0, f"{name} must lie in (0, 1]; got {bad[:5].tolist()}")


def count(n: int, noun: str) -> str:
  """'1 setup', '3 setups'."""
  return f"{n:,} {noun}" if n == 1 else f"{n:,} {noun}s"


def require(ok: bool, message: str) -> None:
  """Raises ValueError(message) unless ``ok``: the one check of inputs before any compute."""
  if not ok:
    raise ValueError(message)
