"""The design of the experiments: which setups a sweep runs, over which grid and seeds.

An experiment is a record of ``EXPERIMENTS``: how its setups follow from a ``SweepConfig``, the
column that tells them apart, the measures its figures show, what makes a cell best, and the
columns of its best-pairs table. Adding an experiment is adding a record (README, "How to add a
strategy, a model reading or an experiment"); the runner, the storage, ``check`` and ``report``
read the records.
"""

import dataclasses
import json
import math
from typing import Callable, Optional

import numpy as np
import pandas as pd

from swarmjax.checks import check_probabilities, require
from swarmjax.runs.records import as_recorded, params_from_json, physics_from_json
from swarmjax.sim.model import STRATEGIES, Model
from swarmjax.sim.params import GOAL_SEARCH_LABELS_CM, GRID_PROBABILITIES, Params
from swarmjax.sim.physics import Physics
from swarmjax.sim.setup import Setup, setup_id


@dataclasses.dataclass(frozen=True)
class Experiment:
  """One experiment of the design.

  Its name is its key in EXPERIMENTS. specs: (SweepConfig, name) -> its SetupSpecs; has_prey:
  whether its setups hold a prey (success and completion time mean something); axis: the trial
  column that tells its setups of one strategy apart, and axis_title its panel title (a format
  string of the value); measures: (column, label) of the per-trial measures its figures map;
  best_by: (summary column, ascending) sort keys, best cell first; best_table: (header, format
  string of a summary row ``r``) columns of its best-pairs table; figures and tables: names of
  the extra figures and tables of ``swarmjax.analysis.report`` it gets; maps: whether the
  report draws its cell maps (an overview per measure and a figure per setup and measure).
  """

  specs: Callable
  has_prey: bool
  axis: str
  axis_title: str
  measures: tuple
  best_by: tuple
  best_table: tuple
  figures: tuple = ()
  tables: tuple = ()
  maps: bool = True


@dataclasses.dataclass(frozen=True)
class SetupSpec:
  """A setup with its experiment and labels."""

  experiment: str
  strategy: str
  n_robots: int
  prey_label_cm: Optional[float] = None  # goal search: thesis label or plain cm
  prey_distance_m: Optional[float] = None
  failure_rate: float = 0.0  # robot failures per robot and second
  n_obstacles: int = 0  # static obstacles each trial draws (swarmjax.sim.arena)
  dynamic_prey: bool = False  # prey that comes and goes (swarmjax.sim.prey)

  @property
  def setup_id(self) -> str:
    return table_name(self.experiment, self.strategy, self.n_robots, self.prey_label_cm,
                      self.failure_rate, self.n_obstacles)

  @property
  def has_prey(self) -> bool:
    return self.prey_label_cm is not None

  def setup(self) -> Setup:
    return Setup(self.n_robots, self.strategy, self.prey_distance_m, self.n_obstacles,
                 self.dynamic_prey)


def table_name(experiment: str, strategy: str, n_robots: int, prey_label_cm=None,
               failure_rate: float = 0.0, n_obstacles: int = 0) -> str:
  """The setup id of a table: ``sim.setup.setup_id``, naming the robot count, the failure rate
  or the obstacle count where it is the experiment's axis (an experiment outside EXPERIMENTS
  names none)."""
  axis = EXPERIMENTS[experiment].axis if experiment in EXPERIMENTS else None
  return setup_id(experiment, strategy, n_robots, prey_label_cm, with_robots=axis == "n_robots",
                  failure_rate=failure_rate if axis == "failure_rate" else None,
                  n_obstacles=n_obstacles if axis == "n_obstacles" else None)


def _chain_formation_specs(config, name: str) -> list:
  return [SetupSpec(name, s, int(n)) for s in config.strategies for n in config.robots]


def _goal_search_specs(config, name: str) -> list:
  return [SetupSpec(name, s, int(config.goal_robots), d,
                    config.params.prey_distance_for_label(d))
          for s in config.strategies for d in config.prey_distances_cm]


def _group_size_specs(config, name: str) -> list:
  """Chain formation (no prey) and goal search at every prey distance, for every group size."""
  metres = config.params.prey_distance_for_label
  return [SetupSpec(name, s, int(n), d, None if d is None else metres(d))
          for s in config.strategies for n in config.group_sizes
          for d in (None, *config.prey_distances_cm)]


def _robot_failures_specs(config, name: str) -> list:
  """Chain formation (no prey) and goal search at every prey distance, the goal-search group,
  for every failure rate."""
  metres = config.params.prey_distance_for_label
  return [SetupSpec(name, s, int(config.goal_robots), d, None if d is None else metres(d),
                    float(rate))
          for s in config.strategies for rate in config.failure_rates
          for d in (None, *config.prey_distances_cm)]


def _obstacles_specs(config, name: str) -> list:
  """Goal search at every prey distance, the goal-search group, for every obstacle count."""
  metres = config.params.prey_distance_for_label
  return [SetupSpec(name, s, int(config.goal_robots), d, metres(d), n_obstacles=int(k))
          for s in config.strategies for k in config.obstacle_counts
          for d in config.prey_distances_cm]


def _dynamic_prey_specs(config, name: str) -> list:
  """Goal search with prey that comes and goes at every prey distance, the goal-search group."""
  metres = config.params.prey_distance_for_label
  return [SetupSpec(name, s, int(config.goal_robots), d, metres(d), dynamic_prey=True)
          for s in config.strategies for d in config.prey_distances_cm]


# What a goal-search experiment reports and how its best pair is chosen.
_GOAL_SEARCH_MEASURES = dict(
    measures=(("success", "success rate"), ("completion_time_s", "completion time (s)")),
    best_by=(("success_rate", False), ("completion_time_s_mean", True)),
    best_table=(("success (95% interval)",
                 "{r.success_rate:.2f} ({r.success_low95:.2f}-{r.success_high95:.2f})"),
                ("completion time (s)",
                 "{r.completion_time_s_mean:.0f} +- {r.completion_time_s_sd:.0f}")))
# What the experiments beyond the thesis share: chain formation (no prey) and goal search in one
# record, drawn against their axis rather than as cell maps.
_BOTH_TASKS = dict(
    has_prey=True,
    measures=(("n_chains", "number of chains"),
              ("max_distance_m", "max distance from the nest (m)"),
              ("success", "success rate")),
    best_by=(("success_rate", False), ("max_distance_m_mean", False)),
    best_table=(("success (95% interval)",
                 "{r.success_rate:.2f} ({r.success_low95:.2f}-{r.success_high95:.2f})"),
                ("max distance (m)", "{r.max_distance_m_mean:.2f} +- {r.max_distance_m_sd:.2f}"),
                ("chains", "{r.n_chains_mean:.2f} +- {r.n_chains_sd:.2f}")),
    maps=False)


EXPERIMENTS = {
    "chain_formation": Experiment(
        _chain_formation_specs, has_prey=False, axis="n_robots",
        axis_title="{:.0f} robots",
        measures=(("n_chains", "number of chains"),
                  ("max_distance_m", "max distance from the nest (m)")),
        best_by=(("max_distance_m_mean", False), ("n_chains_mean", False)),
        best_table=(("max distance (m)",
                     "{r.max_distance_m_mean:.2f} +- {r.max_distance_m_sd:.2f}"),
                    ("chains", "{r.n_chains_mean:.2f} +- {r.n_chains_sd:.2f}"))),
    "goal_search": Experiment(
        _goal_search_specs, has_prey=True, axis="prey_distance_cm",
        axis_title="prey {:g} cm",
        **_GOAL_SEARCH_MEASURES,
        figures=("distance", "over_time", "why"), tables=("held_out",)),
    # Beyond the thesis (its future work): how the group size changes chain formation and goal
    # search, on the thesis's grid. Its setups with a prey are goal search, the others chain
    # formation; a setup's id names its group size (and prey label).
    "group_size": Experiment(
        _group_size_specs, axis="n_robots", axis_title="{:.0f} robots",
        figures=("group_size",), **_BOTH_TASKS),
    # Beyond the thesis: robots that fail while they work (a failed robot stands still, unlit,
    # an obstacle for good), chain formation and goal search against the failure rate.
    "robot_failures": Experiment(
        _robot_failures_specs, axis="failure_rate", axis_title="{:g} failures / robot / s",
        figures=("failures",), **_BOTH_TASKS),
    # Beyond the thesis: goal search behind static obstacles (drawn per seed between the start
    # disc and Params.obstacle_field; swarmjax.sim.arena), against the obstacle count.
    "obstacles": Experiment(
        _obstacles_specs, has_prey=True, axis="n_obstacles", axis_title="{:.0f} obstacles",
        **_GOAL_SEARCH_MEASURES,
        figures=("obstacles",), maps=False),
    # Beyond the thesis: prey that comes and goes (swarmjax.sim.prey): one prey after another at
    # the prey distance and a drawn bearing, each leaving once held for Params.prey_hold_s or
    # after Params.prey_timeout_s; the prey found and how long each waited.
    "dynamic_prey": Experiment(
        _dynamic_prey_specs, has_prey=True, axis="prey_distance_cm", axis_title="prey {:g} cm",
        measures=(("prey_found", "prey found"),
                  ("prey_wait_s", "time from appearance to connection (s)")),
        best_by=(("prey_found_mean", False), ("success_rate", False)),
        best_table=(("prey found", "{r.prey_found_mean:.2f} +- {r.prey_found_sd:.2f}"),
                    ("success (95% interval)",
                     "{r.success_rate:.2f} ({r.success_low95:.2f}-{r.success_high95:.2f})"))),
}
# The experiments of the thesis, the design a sweep runs by default.
THESIS_EXPERIMENTS = ("chain_formation", "goal_search")


@dataclasses.dataclass(frozen=True)
class SweepConfig:
  """What a sweep runs. Defaults: every experiment of the thesis (24 setups x 10,000 trials)."""

  experiments: tuple = THESIS_EXPERIMENTS
  strategies: tuple = STRATEGIES
  robots: tuple = (5, 10)  # chain formation group sizes
  goal_robots: int = 10  # goal search group size
  group_sizes: tuple = (5, 10, 20, 40, 80)  # the group_size experiment's robot counts
  # the robot_failures experiment's rates, per robot and second: by the end of 1,000 s about
  # 0, 10%, 26% and 63% of the robots have failed
  failure_rates: tuple = (0.0, 1e-4, 3e-4, 1e-3)
  # the obstacles experiment's counts: in the default field (3 m) round 10 robots about 0, 0.38,
  # 0.75 and 1.5 obstacles per square metre
  obstacle_counts: tuple = (0, 10, 20, 40)
  prey_distances_cm: tuple = GOAL_SEARCH_LABELS_CM
  seeds: tuple = tuple(range(100))
  steps: int = 10_000
  grid: tuple = GRID_PROBABILITIES
  params: Params = Params()
  physics: Physics = Physics()
  model: Model = Model()

  def __post_init__(self):
    for name in ("experiments", "strategies", "robots", "group_sizes", "failure_rates",
                 "obstacle_counts", "prey_distances_cm", "seeds", "grid"):
      object.__setattr__(self, name, tuple(getattr(self, name)))
    _require(self.experiments, "no experiment selected")
    for e in self.experiments:
      _require(e in EXPERIMENTS, f"unknown experiment {e!r}; choose from {', '.join(EXPERIMENTS)}")
    for s in self.strategies:
      _require(s in STRATEGIES,
               f"unknown strategy {s!r}; choose from {', '.join(STRATEGIES)}")
    _require(self.strategies, "no strategy selected")
    for n in (*self.robots, self.goal_robots, *self.group_sizes):
      _require(isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1,
               f"robot counts must be integers >= 1, got {n!r}")
    for d in self.prey_distances_cm:
      _require(math.isfinite(d) and d > 0,
               f"prey distance {d} cm: the prey must lie outside the nest (nest edge to prey "
               "edge > 0)")
    for rate in self.failure_rates:
      _require(isinstance(rate, (int, float, np.floating)) and not isinstance(rate, bool)
               and math.isfinite(rate) and rate >= 0,
               f"failure rates must be numbers >= 0 (per robot and second), got {rate!r}")
    for k in self.obstacle_counts:
      _require(isinstance(k, (int, np.integer)) and not isinstance(k, bool) and k >= 0,
               f"obstacle counts must be integers >= 0, got {k!r}")
    _require(self.seeds, "no seeds selected")
    for s in self.seeds:
      _require(isinstance(s, (int, np.integer)) and not isinstance(s, bool) and 0 <= s < 2**31,
               f"seeds must be integers in [0, 2**31), got {s!r}")
    for name in ("experiments", "strategies", "robots", "group_sizes", "failure_rates",
                 "obstacle_counts", "prey_distances_cm", "seeds"):
      values = getattr(self, name)
      repeated = sorted({v for v in values if values.count(v) > 1}, key=str)
      _require(not repeated, f"{name.replace('_cm', '').replace('_', ' ')} must not repeat; "
               f"repeated: {', '.join(map(str, repeated))}")
    _require(isinstance(self.steps, (int, np.integer)) and not isinstance(self.steps, bool)
             and self.steps >= 1, f"steps must be an integer >= 1, got {self.steps!r}")
    _require(self.grid, "empty probability grid")
    check_probabilities("grid probabilities", self.grid)
    _require(len(set(self.grid)) == len(self.grid), "grid probabilities must not repeat")
    self.physics.check(self.params)
    for spec in self.setups():
      spec.setup().check(self.params)

  def setups(self) -> list:
    """The SetupSpecs of the selected experiments, in the registry's order."""
    return [spec for name, e in EXPERIMENTS.items() if name in self.experiments
            for spec in e.specs(self, name)]

  def shard(self, index: int, count: int) -> "SweepConfig":
    """Share ``index`` of ``count`` of this design (``swarmjax sweep --shard I/K``): every setup
    and cell, and the seeds at positions index, index + count, ... of the seed list; the shards
    of one design are disjoint, cover it, and ``swarmjax merge`` joins them."""
    _require(isinstance(count, int) and count >= 1 and isinstance(index, int)
             and 0 <= index < count, f"--shard I/K needs 0 <= I < K, got {index}/{count}")
    _require(count <= len(self.seeds), f"--shard {index}/{count}: {len(self.seeds)} seeds cannot "
             f"make {count} shards")
    return dataclasses.replace(self, seeds=self.seeds[index::count])

  def trials(self) -> pd.DataFrame:
    """Canonical trial order of every setup: p_expl_chain, then p_chain_expl, then seed."""
    grid = np.asarray(self.grid, float)
    seeds = np.asarray(self.seeds, np.int64)
    p_ec, p_ce, seed = np.meshgrid(grid, grid, seeds, indexing="ij")
    return pd.DataFrame({"p_expl_chain": p_ec.ravel(), "p_chain_expl": p_ce.ravel(),
                         "seed": seed.ravel()})

  def to_json(self) -> dict:
    d = dataclasses.asdict(self)
    d["params"] = dataclasses.asdict(self.params)
    d["physics"] = dataclasses.asdict(self.physics)
    d["model"] = dataclasses.asdict(self.model)
    return json.loads(json.dumps(d))  # tuples -> lists, as read back

  @classmethod
  def from_json(cls, d: dict) -> "SweepConfig":
    d = dict(d)
    # Configs recorded before the model's readings were options used the first grid's; fields
    # a config predates read as the code that wrote it ran (config.as_recorded).
    model = Model(**as_recorded(Model, d.pop("model", dataclasses.asdict(Model.v1()))))
    robots = (*d.get("robots", cls.robots), d.get("goal_robots", cls.goal_robots),
              *(d.get("group_sizes", cls.group_sizes)
                if "group_size" in d.get("experiments", ()) else ()))
    physics = physics_from_json(d.pop("physics"), robots)
    params = params_from_json(d.pop("params"), robots)
    return cls(params=params, physics=physics, model=model,
               **{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})



_require = require


# Named subsets of the design (``swarmjax sweep --preset``): SweepConfig fields.
PRESETS = {
    # A small subset that writes every kind of file in about a minute on 2 CPU cores.
    "smoke": dict(strategies=("moving",), robots=(5,), prey_distances_cm=(180,),
                  seeds=tuple(range(4)), steps=300, grid=(0.01, 0.1, 1.0)),
}

# Control steps a batch runs between two looks at the clock (progress, --time-limit): a run
# option, not a model one (the steps are those of one scan either way).
SEGMENT_STEPS = 1000
