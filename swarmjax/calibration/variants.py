"""Model variants (readings and parameter overrides as named records), the sets of them a run
scores, and the calibration's design (``CalibrationConfig``)."""

import dataclasses

import numpy as np
import pandas as pd

from swarmjax.checks import check_probabilities, require
from swarmjax.runs.records import model_from_json, params_from_json, physics_from_json, to_json
from swarmjax.sim.model import CHOICES, STRATEGIES, Model
from swarmjax.sim.params import GRID_PROBABILITIES, V1_PARAM_VALUES, Params
from swarmjax.sim.physics import Physics
from swarmjax.sim.setup import Setup


@dataclasses.dataclass(frozen=True)
class Variant:
  """A model variant: readings and parameter overrides (name -> value), with a label."""

  name: str
  model: Model = Model()
  params: tuple = ()  # ((field, value), ...), applied to the calibration's base Params

  def apply(self, base: Params) -> Params:
    return dataclasses.replace(base, **dict(self.params))

  def to_json(self) -> dict:
    return {"name": self.name, "model": dataclasses.asdict(self.model),
            "params": dict(self.params)}

  @classmethod
  def from_json(cls, d: dict) -> "Variant":
    """A recorded variant, its model read as the code that wrote it ran (runs.records)."""
    return cls(d["name"], model_from_json(d["model"]), tuple(sorted(d["params"].items())))


def one_at_a_time(base: Variant) -> list:
  """``base`` and, for every model reading and each calibrated parameter, ``base`` with that
  one thing changed (every other choice of a reading, and the listed parameter values)."""
  out = [base]
  for name, choices in CHOICES.items():
    for choice in choices:
      if choice != getattr(base.model, name):
        out.append(dataclasses.replace(
            base, name=f"{name}={choice}", model=dataclasses.replace(base.model, **{name: choice})))
  for field, values in SENSITIVITY_PARAMS.items():
    for value in values:
      params = dict(base.params)
      if getattr(base.apply(Params()), field) != value:
        params[field] = value
        out.append(dataclasses.replace(base, name=f"{field}={value:g}",
                                       params=tuple(sorted(params.items()))))
  return out


def varied(base: Variant, changes) -> list:
  """``base`` changed one thing at a time, one variant per entry of ``changes``, in order: an
  entry is a (name, value) pair, or a tuple of them for one variant that changes them together
  (a reading and the parameter it implies, say), each name a model reading (a ``Model`` field)
  or a parameter (a ``Params`` field). A variant is named ``name=value`` (joined by ``+``). The
  same name may come twice with two values (two readings of one option)."""
  out = []
  for change in changes:
    pairs = (change,) if isinstance(change[0], str) else tuple(change)
    model = {k: v for k, v in pairs if k in CHOICES}
    params = {k: v for k, v in pairs if k not in CHOICES}
    name = "+".join(f"{k}={v}" if isinstance(v, str) else f"{k}={v:g}" for k, v in pairs)
    out.append(dataclasses.replace(
        base, name=name, model=dataclasses.replace(base.model, **model),
        params=tuple(sorted({**dict(base.params), **params}.items()))))
  return out


def v1_variant() -> Variant:
  """The first full grid's readings and parameters."""
  return Variant("v1", Model.v1(), tuple(sorted(V1_PARAM_VALUES.items())))


def defaults_variant() -> Variant:
  return Variant("defaults", Model(), ())


VARIANT_SETS = {
    "defaults": lambda: [defaults_variant()],
    "compare": lambda: [v1_variant(), defaults_variant()],
    "sensitivity": lambda: one_at_a_time(v1_variant()),
    "sensitivity-defaults": lambda: one_at_a_time(defaults_variant()),
}


# Parameters the thesis leaves open or contradicts (docs/calibration.md), and the values tried
# (a one-at-a-time set skips the base's own).
SENSITIVITY_PARAMS = {
    "v_max": (0.075, 0.15),  # Table 3.3's 7.5 cm/s against B1's 10-15 s circle
    "g_mp_last": (0.175, 0.35, 0.7),  # 3.4.3.2's 0.7 against B2's one circle in five minutes
    "camera_colour_noise": (0.0, 0.001, 0.01),  # the thesis: "some noise"
    "camera_distance_noise": (0.0, 0.02),
}


@dataclasses.dataclass(frozen=True)
class CalibrationConfig:
  """The chain-formation design at reduced size: every variant x strategy x robot count x
  grid pair x seed, ``steps`` control steps each."""

  variants: tuple
  strategies: tuple = STRATEGIES
  robots: tuple = (5, 10)
  grid: tuple = GRID_PROBABILITIES
  seeds: tuple = tuple(range(20))
  steps: int = 10_000
  params: Params = Params()
  physics: Physics = Physics()

  def __post_init__(self):
    names = [v.name for v in self.variants]
    require(names and len(set(names)) == len(names), "variants need distinct names")
    require(all(s in STRATEGIES for s in self.strategies), "unknown strategy")
    check_probabilities("grid", self.grid)
    require(len(self.seeds) >= 2, "at least 2 seeds (standard errors)")
    require(isinstance(self.steps, int) and self.steps >= 1, "steps must be an int >= 1")
    for v in self.variants:
      params = v.apply(self.params)
      self.physics.check(params)
      for n in self.robots:
        Setup(n, None).check(params)

  def groups(self) -> dict:
    """Variants grouped by the Params they run with (one compile per group and robot count)."""
    out = {}
    for v in self.variants:
      out.setdefault(v.apply(self.params), []).append(v)
    return out

  def trials(self, variants) -> pd.DataFrame:
    """Trial order of a group: variant, strategy, p_expl_chain, p_chain_expl, seed."""
    g = np.asarray(self.grid, float)
    rows = [(v.name, s, a, b, seed) for v in variants for s in self.strategies for a in g
            for b in g for seed in self.seeds]
    return pd.DataFrame(rows, columns=["variant", "strategy", "p_expl_chain", "p_chain_expl",
                                       "seed"])

  def to_json(self) -> dict:
    return to_json({
        "variants": [v.to_json() for v in self.variants], "strategies": self.strategies,
        "robots": self.robots, "grid": self.grid, "seeds": self.seeds, "steps": self.steps,
        "params": dataclasses.asdict(self.params), "physics": dataclasses.asdict(self.physics)})

  @classmethod
  def from_json(cls, d: dict) -> "CalibrationConfig":
    """A recorded config (calibration.json's "config"), read as the code that wrote it ran."""
    return cls(variants=tuple(Variant.from_json(v) for v in d["variants"]),
               strategies=tuple(d["strategies"]), robots=tuple(d["robots"]),
               grid=tuple(d["grid"]), seeds=tuple(d["seeds"]), steps=int(d["steps"]),
               params=params_from_json(d["params"], d["robots"]),
               physics=physics_from_json(d["physics"], d["robots"]))


