"""Command-line values: seed ranges, lists, and NAME=VALUE overrides of a config record."""

import argparse
import dataclasses

from swarmjax.sim.physics import Physics


def parse_seeds(text: str) -> tuple:
  """'0-99', '3', '0,5,7-9' -> tuple of ints."""
  seeds = []
  for part in text.split(","):
    part = part.strip()
    lo, sep, hi = part.partition("-")
    try:
      if sep:
        a, b = int(lo), int(hi)
        if b < a:
          raise ValueError
        seeds += range(a, b + 1)
      else:
        seeds.append(int(part))
    except ValueError:
      raise argparse.ArgumentTypeError(
          f"seeds must be integers or ranges like 0-99, got {part!r}") from None
  return tuple(seeds)


def parse_list(kind, name):
  def parse(text):
    try:
      return tuple(kind(v) for v in text.split(",") if v.strip())
    except ValueError:
      raise argparse.ArgumentTypeError(f"{name}: expected a comma-separated list of "
                                       f"{kind.__name__}s, got {text!r}") from None
  return parse


def parse_overrides(pairs, cls, what):
  """['d_chain=0.35', ...] -> dict of typed field values of dataclass ``cls``."""
  fields = {f.name: f for f in dataclasses.fields(cls)}
  out = {}
  for pair in pairs or ():
    name, sep, value = pair.partition("=")
    if not sep or name not in fields:
      raise ValueError(f"--{what} {pair!r}: expected NAME=VALUE with NAME one of "
                       f"{', '.join(fields)}")
    default = getattr(cls(), name)
    try:
      if isinstance(default, str) or default is None:
        out[name] = value
      elif isinstance(default, bool):
        if value.lower() not in ("true", "false", "1", "0"):
          raise ValueError
        out[name] = value.lower() in ("true", "1")
      elif isinstance(default, tuple):
        out[name] = tuple(float(v) for v in value.split(","))
      else:
        out[name] = type(default)(value)
    except ValueError:
      kind = {"int": "an integer", "float": "a number", "bool": "true or false",
              "tuple": "a comma-separated list of numbers"}[type(default).__name__]
      raise ValueError(f"--{what} {pair!r}: {value!r} is not {kind}") \
        from None
  return out


def physics_overrides(pairs, params) -> Physics:
  """--physics pairs -> Physics; ``substeps=S`` alone also sets the timestep to t_control / S,
  so that the substeps still fill one control step."""
  values = parse_overrides(pairs, Physics, "physics")
  if "substeps" in values and "timestep" not in values and values["substeps"] >= 1:
    values["timestep"] = params.t_control / values["substeps"]
  return Physics(**values)
