"""Calibration: the chain-formation design at reduced size, run for several model variants at
once and scored claim by claim against what the thesis reports (docs/calibration.md).

A *variant* is a named record: a ``Model`` (readings, which travel as data: any number of them
share one compiled program) and overrides of ``Params`` (which shape the program: one compile
per distinct set). ``run_calibration`` runs every variant over strategies x robot counts x the
probability grid x seeds, in resumable chunks; ``score`` turns one variant's trials into the
table of claims C1-C7 and D1-D8, each with its measured value, standard error and verdict; the
explorer's circle time around the nest (B1) comes from a scripted scene, ``explorer_circle``.
"""

import dataclasses
import glob
import json
import math
import os
import time
import warnings
from typing import Callable, Optional

import numpy as np
import pandas as pd

from swarmjax import config as cfg
from swarmjax.config import MAX_OVERLAP_M, Model, Params, Physics, require
from swarmjax.design import SweepConfig
from swarmjax.storage import (atomic_write, read_metadata, read_trials, recorded_metadata,
                              write_json, write_text)

CM = 100.0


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


def one_at_a_time(base: Variant) -> list:
  """``base`` and, for every model reading and each calibrated parameter, ``base`` with that
  one thing changed (every other choice of a reading, and the listed parameter values)."""
  out = [base]
  for name, choices in cfg.CHOICES.items():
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
    model = {k: v for k, v in pairs if k in cfg.CHOICES}
    params = {k: v for k, v in pairs if k not in cfg.CHOICES}
    name = "+".join(f"{k}={v}" if k in cfg.CHOICES else f"{k}={v:g}" for k, v in pairs)
    out.append(dataclasses.replace(
        base, name=name, model=dataclasses.replace(base.model, **model),
        params=tuple(sorted({**dict(base.params), **params}.items()))))
  return out


def v1_variant() -> Variant:
  """The first full grid's readings and parameters."""
  return Variant("v1", Model.v1(), tuple(sorted(cfg.V1_PARAM_VALUES.items())))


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
  strategies: tuple = cfg.STRATEGIES
  robots: tuple = (5, 10)
  grid: tuple = cfg.GRID_PROBABILITIES
  seeds: tuple = tuple(range(20))
  steps: int = 10_000
  params: Params = Params()
  physics: Physics = Physics()

  def __post_init__(self):
    names = [v.name for v in self.variants]
    require(names and len(set(names)) == len(names), "variants need distinct names")
    require(all(s in cfg.STRATEGIES for s in self.strategies), "unknown strategy")
    cfg.check_probabilities("grid", self.grid)
    require(len(self.seeds) >= 2, "at least 2 seeds (standard errors)")
    require(isinstance(self.steps, int) and self.steps >= 1, "steps must be an int >= 1")
    for v in self.variants:
      params = v.apply(self.params)
      self.physics.check(params)
      for n in self.robots:
        cfg.Setup(n, None).check(params)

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
    return _json({
        "variants": [v.to_json() for v in self.variants], "strategies": self.strategies,
        "robots": self.robots, "grid": self.grid, "seeds": self.seeds, "steps": self.steps,
        "params": dataclasses.asdict(self.params), "physics": dataclasses.asdict(self.physics)})


def _with_defaults(record: dict) -> dict:
  """``record`` (a manifest, its config under "config" or at the top) with the ``Physics`` and
  ``Model`` fields it predates filled in as the code that wrote it behaved
  (``config.as_recorded``): a folder written before a field existed resumes rather than being
  refused."""
  config = dict(record.get("config", record))
  if "physics" in config:
    config["physics"] = _json(cfg.as_recorded(Physics, config["physics"]))
  if "variants" in config:
    config["variants"] = [{**v, "model": _json(cfg.as_recorded(Model, v["model"]))}
                          for v in config["variants"]]
  return {**record, "config": config} if "config" in record else config


def _json(d: dict) -> dict:
  return json.loads(json.dumps(d))  # tuples -> lists, as a record reads back


def _own_folder(manifest: str, record: dict) -> None:
  """Claims a folder for ``record`` through its manifest: writes it the first time, and refuses
  a folder whose manifest records anything else (its chunks would not be this run's)."""
  if os.path.exists(manifest):
    with open(manifest) as f:
      require(_with_defaults(json.load(f)) == _with_defaults(record),
              f"{os.path.dirname(manifest)!r} holds a calibration with "
              f"another config ({os.path.basename(manifest)}); use another folder")
  else:
    write_json(record, manifest)


def _write_chunk(frame: pd.DataFrame, path: str) -> pd.DataFrame:
  """Writes a finished chunk whole (a killed run leaves none half-written); returns it."""
  with atomic_write(path) as tmp:
    frame.to_parquet(tmp, index=False)
  return frame


def _resumed_chunk(path: str, rows: pd.DataFrame) -> pd.DataFrame:
  """The chunk an earlier run wrote at ``path``, refused unless it holds ``rows``: a run whose
  chunks were of another size (``--chunk``, or another device's default) cut the trials
  elsewhere."""
  frame = pd.read_parquet(path)
  same = len(frame) == len(rows) and all(
      np.array_equal(frame[c].to_numpy(), rows[c].to_numpy()) for c in rows.columns)
  require(same, f"{path} holds other trials than this run's chunk of {len(rows)}: it was "
          f"written with chunks of {len(frame)} trials; pass --chunk {len(frame)} to resume it, "
          "or use another folder")
  return frame


def batch_inputs(setup, params: Params, steps: int, rows: pd.DataFrame, by_name: dict) -> tuple:
  """(seeds, knobs) as JAX arrays for trial rows (variant, strategy, p_expl_chain, p_chain_expl,
  seed), checked before any compute; ``by_name``: variant name -> Variant."""
  import jax.numpy as jnp

  from swarmjax.batch import validate_batch
  from swarmjax.knobs import as_jax, knobs
  seeds, p_ec, p_ce = validate_batch(setup, params, rows["seed"].to_numpy(),
                                     rows["p_expl_chain"].to_numpy(),
                                     rows["p_chain_expl"].to_numpy(), steps)
  k = knobs(list(rows["strategy"]), [by_name[v].model for v in rows["variant"]], p_ec, p_ce)
  return jnp.asarray(seeds), as_jax(k)


def run_calibration(config: CalibrationConfig, out_dir: str, chunk: Optional[int] = None,
                    progress: Callable[[str], None] = print) -> pd.DataFrame:
  """Runs (or resumes) every trial of ``config`` into ``out_dir``; returns all trials.

  Chunks are written whole to ``out_dir/chunks``; a rerun skips those that exist. A folder made
  with another config is refused.
  """
  import jax

  from swarmjax.batch import compiled_batch, diagnostic_columns
  from swarmjax.storage import git_commit
  from swarmjax.sweep import auto_chunk
  from swarmjax.metrics import Outcome

  os.makedirs(os.path.join(out_dir, "chunks"), exist_ok=True)
  _own_folder(os.path.join(out_dir, "calibration.json"), {"config": config.to_json()})
  commit, device = git_commit(), f"{jax.device_count()} x {jax.devices()[0].device_kind}"
  by_name = {v.name: v for v in config.variants}
  frames = []
  for g, (params, variants) in enumerate(config.groups().items()):
    trials = config.trials(variants)
    for n in config.robots:
      setup = cfg.Setup(n, None)
      size = chunk or auto_chunk(n, params, config.physics, 1)
      n_chunks = math.ceil(len(trials) / size)
      fn = compiled = None
      for k in range(n_chunks):
        path = os.path.join(out_dir, "chunks", f"g{g}-n{n}-{k:04d}.parquet")
        rows = trials.iloc[k * size:(k + 1) * size]
        if os.path.exists(path):
          frames.append(_resumed_chunk(path, rows))
          continue
        pad = size - len(rows)
        padded = pd.concat([rows, rows.iloc[[-1] * pad]]) if pad else rows
        seeds, k_all = batch_inputs(setup, params, config.steps, padded, by_name)
        if fn is None:
          mjx_model, fn = compiled_batch(setup, params, config.physics, config.steps)
          t0 = time.perf_counter()
          compiled = fn.lower(mjx_model, seeds, k_all).compile()
          progress(f"compiled {n} robots, group {g} in {time.perf_counter() - t0:.1f} s")
        t0 = time.perf_counter()
        outcome, _ = compiled(mjx_model, seeds, k_all)
        outcome = Outcome(*(np.asarray(x)[:len(rows)] for x in outcome))
        seconds = time.perf_counter() - t0
        frame = rows.reset_index(drop=True).assign(
            n_robots=n, n_chains=outcome.n_chains, max_distance_m=outcome.max_distance,
            chain_length=outcome.chain_length, nan=outcome.nan,
            max_penetration_m=outcome.max_penetration, **diagnostic_columns(outcome),
            device=device, commit=commit)
        frames.append(_write_chunk(frame, path))
        progress(f"{n} robots, group {g}: chunk {k + 1}/{n_chunks}, {len(rows)} trials in "
                 f"{seconds:.1f} s ({len(rows) / seconds:.1f} trials/s)")
  return pd.concat(frames, ignore_index=True)


# The independent check beside the score (issue 15's table): goal search with 10 robots on a
# 4 x 4 sub-grid, one prey distance per strategy. Never tuned on: it is reported, not scored.
GOAL_SETUPS = (("static", 180), ("aligning", 225), ("moving", 270))
GOAL_P_EXPL_CHAIN = (0.005, 0.02, 0.1, 0.5)
GOAL_P_CHAIN_EXPL = (0.001, 0.02, 0.2, 1.0)
GOAL_ROBOTS = 10


def run_goal_cells(config: CalibrationConfig, out_dir: str, seeds: tuple,
                   progress: Callable[[str], None] = print) -> pd.DataFrame:
  """Goal search (GOAL_SETUPS, the 4 x 4 sub-grid, ``seeds``) for every variant of ``config``,
  one batch per parameter group and prey distance, resumable from ``out_dir/goal-chunks``.
  Returns one row per trial: variant, strategy, prey label, pair, seed, success, completion
  time, nan, device. ``out_dir/goal.json`` records what the chunks hold (a folder holding other
  ones is refused)."""
  import jax

  from swarmjax.batch import compiled_batch
  from swarmjax.metrics import Outcome

  os.makedirs(os.path.join(out_dir, "goal-chunks"), exist_ok=True)
  recorded = config.to_json()
  _own_folder(os.path.join(out_dir, "goal.json"), {
      **{k: recorded[k] for k in ("variants", "steps", "params", "physics")},
      "goal_seeds": list(seeds)})
  device = f"{jax.device_count()} x {jax.devices()[0].device_kind}"
  by_name = {v.name: v for v in config.variants}
  frames = []
  for g, (params, variants) in enumerate(config.groups().items()):
    for strategy, label in GOAL_SETUPS:
      path = os.path.join(out_dir, "goal-chunks", f"g{g}-{strategy}-d{label}.parquet")
      if os.path.exists(path):
        frames.append(pd.read_parquet(path))
        continue
      rows = pd.DataFrame([(v.name, strategy, label, a, b, seed) for v in variants
                           for a in GOAL_P_EXPL_CHAIN for b in GOAL_P_CHAIN_EXPL for seed in seeds],
                          columns=["variant", "strategy", "prey_distance_cm", "p_expl_chain",
                                   "p_chain_expl", "seed"])
      setup = cfg.Setup(GOAL_ROBOTS, None, params.prey_distance_for_label(label))
      seed_arr, k_all = batch_inputs(setup, params, config.steps, rows, by_name)
      mjx_model, fn = compiled_batch(setup, params, config.physics, config.steps)
      t0 = time.perf_counter()
      outcome, _ = fn(mjx_model, seed_arr, k_all)
      outcome = Outcome(*(np.asarray(x) for x in outcome))
      frame = rows.assign(success=outcome.success.astype(bool),
                          completion_time_s=outcome.completion_time, nan=outcome.nan,
                          device=device)
      frames.append(_write_chunk(frame, path))
      progress(f"goal search {strategy} d{label}, group {g}: {len(rows)} trials in "
               f"{time.perf_counter() - t0:.1f} s (compile included)")
  return pd.concat(frames, ignore_index=True)


def goal_table(trials: pd.DataFrame) -> pd.DataFrame:
  """Per variant and goal setup: the success rate of the best of the 16 cells with its binomial
  SE (biased upwards by the choice), the best cell chosen on the even seeds and read on the odd
  ones, and the mean over the 16 cells. Rows in the order of cfg.STRATEGIES, then of the
  variants as they first appear (the same whether the trials come from a run or from chunks)."""
  rows = []
  order = trials.strategy.map(cfg.STRATEGIES.index)
  trials = trials.iloc[np.argsort(order.to_numpy(), kind="stable")]
  for (variant, strategy, label), sub in trials.groupby(["variant", "strategy",
                                                         "prey_distance_cm"], sort=False):
    rates = sub.groupby(["p_expl_chain", "p_chain_expl"])["success"].agg(["mean", "size"])
    best = rates["mean"].idxmax()
    p, n = rates.loc[best, "mean"], rates.loc[best, "size"]
    even = sub[sub.seed % 2 == 0].groupby(["p_expl_chain", "p_chain_expl"])["success"].mean()
    chosen = even.idxmax()
    odd = sub[(sub.seed % 2 == 1) & (sub.p_expl_chain == chosen[0])
              & (sub.p_chain_expl == chosen[1])]["success"]
    rows.append({"variant": variant, "strategy": strategy, "prey_distance_cm": label,
                 "best": p, "best_se": math.sqrt(p * (1 - p) / n),
                 "best_pair": tuple(float(x) for x in best),
                 "held_out": odd.mean(), "held_out_n": len(odd), "grid_mean": sub.success.mean(),
                 "seeds": sub.seed.nunique()})
  return pd.DataFrame(rows)


def read_goal_chunks(out_dir: str) -> Optional[pd.DataFrame]:
  """The goal-search trials a calibration folder's goal chunks hold (None without any)."""
  paths = sorted(glob.glob(os.path.join(out_dir, "goal-chunks", "*.parquet")))
  return pd.concat(map(pd.read_parquet, paths), ignore_index=True) if paths else None


def write_goal_outputs(out_dir: str, trials: pd.DataFrame) -> str:
  """goal.csv and goal.md (the table of goal_table; the horizon from the folder's goal.json,
  the card from the trials) in ``out_dir``; returns goal.md's text."""
  with open(os.path.join(out_dir, "goal.json")) as f:
    recorded = json.load(f)
  seconds = recorded["steps"] * recorded["params"]["t_control"]
  card = ", ".join(sorted(set(trials["device"])))
  table = goal_table(trials)
  table.to_csv(os.path.join(out_dir, "goal.csv"), index=False)
  lines = ["# Goal search beside the calibration (not scored, never tuned on)", "",
           f"{GOAL_ROBOTS} robots, {seconds:,.0f} s, sub-grid P e->c {GOAL_P_EXPL_CHAIN} x "
           f"P c->e {GOAL_P_CHAIN_EXPL}, {table.seeds.max()} seeds a cell, on {card}. Best "
           "cell: success of the best of 16 cells (biased upwards) +- binomial SE; held out: "
           "the best cell on the even seeds, read on the odd ones; grid: the mean over the 16 "
           "cells.", "",
           "| variant | " + " | ".join(f"{s} {d} cm: best / held out / grid"
                                      for s, d in GOAL_SETUPS) + " |",
           "|---|" + "---|" * len(GOAL_SETUPS)]
  for variant, sub in table.groupby("variant", sort=False):
    cells = []
    for strategy, label in GOAL_SETUPS:
      r = sub[(sub.strategy == strategy) & (sub.prey_distance_cm == label)]
      cells.append("-" if r.empty else (f"{r.best.iloc[0]:.0%} +- {r.best_se.iloc[0]:.0%} / "
                                        f"{r.held_out.iloc[0]:.0%} / {r.grid_mean.iloc[0]:.0%}"))
    lines.append(f"| {variant} | " + " | ".join(cells) + " |")
  text = "\n".join(lines) + "\n"
  write_text(text, os.path.join(out_dir, "goal.md"))
  return text


def read_chunks(out_dir: str) -> pd.DataFrame:
  """Every trial a calibration folder's chunks hold (finished or not), and a ``complete``
  column: whether the trial's variant has chunks for every robot count the folder ran."""
  paths = sorted(glob.glob(os.path.join(out_dir, "chunks", "*.parquet")))
  require(paths, f"{out_dir!r} holds no calibration chunks")
  trials = pd.concat([pd.read_parquet(p) for p in paths], ignore_index=True)
  counts = trials.groupby("variant")["n_robots"].nunique()
  return trials.assign(complete=trials["variant"].map(counts == trials["n_robots"].nunique()))


def scenes(params: Params, physics: Physics = Physics(), seeds: int = 8) -> dict:
  """The scripted behaviour claims at ``params``: B1 (explorer_circle, ``seeds`` seeds) and B2
  (chain_turns, 2 seeds)."""
  return {"B1": explorer_circle(params, physics, seeds=range(seeds)),
          "B2": chain_turns(params, physics)}


def recorded_scenes(out_dir: str, variants, seeds: int = 8) -> dict:
  """scenes() of the named variants at the Params and Physics a folder recorded."""
  with open(os.path.join(out_dir, "calibration.json")) as f:
    recorded = json.load(f)["config"]
  base = Params(**recorded["params"])
  physics = Physics(**{k: tuple(v) if isinstance(v, list) else v
                       for k, v in recorded["physics"].items()})
  by_params = {}
  for v in recorded["variants"]:
    if v["name"] in variants:
      by_params.setdefault(dataclasses.replace(base, **v["params"]), []).append(v["name"])
  out = {}
  for params, names in by_params.items():
    measured = scenes(params, physics, seeds)
    out.update({name: measured for name in names})
  return out


# --- scoring --------------------------------------------------------------------------------
MEASURES = {"connected": "max_distance_m", "any_lit": "max_distance_any_m"}
DIAGNOSTICS = ("n_lit", "n_connected", "lit_mean", "connected_mean", "link_breaks")


def cell_table(trials: pd.DataFrame) -> pd.DataFrame:
  """Per (variant, strategy, n_robots, p_expl_chain, p_chain_expl): mean, sd and SE over seeds
  of the number of chains and of the distance (cm) under each measure of MEASURES
  (``distance``: connected members, ``distance_any_lit``), and the diagnostics' means."""
  keys = ["variant", "strategy", "n_robots", "p_expl_chain", "p_chain_expl"]
  t = trials.assign(**{("distance" if m == "connected" else f"distance_{m}"): trials[c] * CM
                       for m, c in MEASURES.items()})
  measured = ["n_chains"] + [c for c in t.columns if c.startswith("distance")]
  g = t.groupby(keys)
  out = g[measured].mean().rename(columns={"n_chains": "chains"})
  sd = g[measured].std().rename(columns={"n_chains": "chains"})
  out = out.join(sd.add_suffix("_sd"))
  out["n"] = g.size()
  for column in measured:
    name = "chains" if column == "n_chains" else column
    out[f"{name}_se"] = out[f"{name}_sd"] / np.sqrt(out["n"])
  extra = [c for c in t.columns if c in DIAGNOSTICS or c.startswith("time_")]
  out = out.join(g[extra].mean())
  if "max_penetration_m" in t.columns:
    out["max_penetration_mm"] = g["max_penetration_m"].max() * 1000
  return out.reset_index()


def with_measure(cells: pd.DataFrame, measure: str) -> pd.DataFrame:
  """``cells`` whose ``distance`` columns hold the distance under ``measure``."""
  if measure == "connected":
    return cells
  suffix = f"distance_{measure}"
  return cells.assign(distance=cells[suffix], distance_sd=cells[f"{suffix}_sd"],
                      distance_se=cells[f"{suffix}_se"])


def _grid(cells, strategy, n, column="distance"):
  """(10, 10) array over (p_expl_chain rows, p_chain_expl columns), sorted ascending."""
  sub = cells[(cells.strategy == strategy) & (cells.n_robots == n)]
  return sub.pivot(index="p_expl_chain", columns="p_chain_expl", values=column)


def _spearman(x, y) -> float:
  return float(pd.Series(x).rank().corr(pd.Series(y).rank()))


def _fraction(mask) -> tuple:
  """(fraction, binomial SE) of a boolean array."""
  f = float(np.mean(mask))
  return f, math.sqrt(f * (1 - f) / max(np.size(mask), 1))


@dataclasses.dataclass(frozen=True)
class Claim:
  """One checkable claim: id, what the thesis reports, how it is tested here, the test."""

  id: str
  thesis: str
  test: str
  fn: Callable  # cells -> (value, se, detail, holds)


def _c1(c):
  sub = c[c.strategy.isin(["static", "aligning"])]
  value, se = _fraction((sub.chains >= 0.5) & (sub.chains <= 3.5))
  return value, se, f"cell means {sub.chains.min():.2f}-{sub.chains.max():.2f}", value >= 0.95


def _c2(c):
  a, b = (c[c.strategy == s].sort_values(["n_robots", "p_expl_chain", "p_chain_expl"])
          for s in ("static", "aligning"))
  diff = np.abs(a.chains.to_numpy() - b.chains.to_numpy())
  se = math.sqrt(float((a.chains_se.to_numpy()**2 + b.chains_se.to_numpy()**2).sum())) / len(diff)
  return float(diff.mean()), se, "mean |static - aligning| over cells", diff.mean() <= 0.5


def _c3(c):
  values, details, ok = [], [], True
  for s in ("static", "aligning"):
    g = _grid(c, s, 5, "chains")
    corner = g.loc[g.index >= 0.5, g.columns <= 0.002].to_numpy()
    values.append(corner.mean())
    top = np.unravel_index(np.nanargmax(g.to_numpy()), g.shape)
    details.append(f"{s}: max {g.to_numpy().max():.2f} at P e->c {g.index[top[0]]:g}, "
                   f"P c->e {g.columns[top[1]]:g}")
    ok &= bool(corner.mean() >= g.to_numpy().max() - 0.3 and 2.3 <= corner.mean() <= 3.7)
  se = _se_of(c, ("static", "aligning"), 5, lambda p_ec, p_ce: (p_ec >= 0.5) & (p_ce <= 0.002))
  return float(np.mean(values)), se, "; ".join(details), ok


def _se_of(c, strategies, n, where, column="chains"):
  sub = c[c.strategy.isin(strategies) & (c.n_robots == n)]
  sub = sub[where(sub.p_expl_chain, sub.p_chain_expl)]
  return float(np.sqrt((sub[f"{column}_se"]**2).sum()) / max(len(sub), 1))


def _c4(c):
  effects = {}
  for label, rows in (("high", lambda p: p >= 0.2), ("low", lambda p: p <= 0.005)):
    e = []
    for s in ("static", "aligning"):
      g = _grid(c, s, 5, "chains")
      g = g.loc[rows(g.index)]
      e.append(g.loc[:, g.columns <= 0.005].to_numpy().mean()
               - g.loc[:, g.columns >= 0.2].to_numpy().mean())
    effects[label] = float(np.mean(e))
  ok = abs(effects["high"]) >= 0.5 and abs(effects["low"]) <= 0.5 * abs(effects["high"])
  se = _se_of(c, ("static", "aligning"), 5, lambda a, b: (a >= 0.2) & ((b <= 0.005) | (b >= 0.2)))
  return effects["high"], 2 * se, (f"chains at P c->e <= 0.005 minus >= 0.2: {effects['high']:.2f} "
                                   f"where P e->c >= 0.2, {effects['low']:.2f} where <= 0.005"), ok


def _c5(c):
  five = c[(c.strategy == "moving") & (c.n_robots == 5)]
  ten = c[(c.strategy == "moving") & (c.n_robots == 10)]
  at_most_two, _ = _fraction(five.chains <= 2)
  one, se = _fraction((five.chains >= 0.75) & (five.chains <= 1.25))
  ten_in, _ = _fraction((ten.chains >= 0.75) & (ten.chains <= 2.25))
  return one, se, (f"5 robots: {at_most_two:.0%} of cells <= 2, {one:.0%} within 1 +- 0.25; "
                   f"10 robots: {ten_in:.0%} in [0.75, 2.25]"), \
      at_most_two >= 0.9 and one >= 0.25 and ten_in >= 0.9


def _c6(c):
  sub = c[(c.strategy == "moving") & (c.n_robots == 5) & (c.p_expl_chain <= 0.005)
          & (c.p_chain_expl <= 0.005)]
  sd, mean = float(sub.chains_sd.mean()), float(sub.chains.mean())
  se = float(sub.chains_sd.std(ddof=1) / math.sqrt(len(sub)))
  return sd, se, f"mean {mean:.2f} chains over the 9 cells", sd <= 0.5 and 0.75 <= mean <= 1.25


def _c7(c):
  d, ses, top = [], [], 0.0
  for s in ("static", "aligning"):
    a, b = (c[(c.strategy == s) & (c.n_robots == n)] for n in (5, 10))
    d.append(b.chains.mean() - a.chains.mean())
    ses.append(math.sqrt((a.chains_se**2).sum() + (b.chains_se**2).sum()) / len(a))
    top = max(top, float(b.chains.max()))
  return float(np.mean(d)), float(np.mean(ses)), f"largest 10-robot cell {top:.2f}", \
      float(np.mean(d)) <= 0.5 and top <= 3.7


def _range(strategy, ranges):
  def fn(c):
    details, ok, worst, se = [], True, 0.0, 0.0
    for n, (lo, hi) in ranges.items():
      sub = c[(c.strategy == strategy) & (c.n_robots == n)]
      low, high = float(sub.distance.min()), float(sub.distance.max())
      err = max(abs(low - lo) / lo, abs(high - hi) / hi)
      ok &= err <= 0.25
      if err >= worst:
        worst = err
        se = float(sub.distance_se.loc[sub.distance.idxmax()])
      details.append(f"{n} robots {low:.0f}-{high:.0f} cm (thesis {lo}-{hi})")
    return worst, se / min(hi for _, hi in ranges.values()), "; ".join(details), ok
  return fn


def _d4(c, draws: int = 200):
  """The largest (least negative) of the 12 rhos, and its SE from seed noise: the rho of that
  grid recomputed on ``draws`` copies of the cell means each shifted by a normal draw of its SE
  (a fixed generator, so the table is reproducible)."""
  rhos = []
  for s in cfg.STRATEGIES:
    for n in (5, 10):
      sub = c[(c.strategy == s) & (c.n_robots == n)]
      for p in ("p_expl_chain", "p_chain_expl"):
        rhos.append((_spearman(np.log(sub[p]), sub.distance), sub, p))
  worst, sub, p = max(rhos, key=lambda r: r[0])
  rng = np.random.default_rng(0)
  noisy = sub.distance.to_numpy() + rng.normal(size=(draws, len(sub))) * sub.distance_se.to_numpy()
  log_p = np.log(sub[p]).to_numpy()
  se = float(np.std([_spearman(log_p, y) for y in noisy], ddof=1))
  low = min(r[0] for r in rhos)
  return worst, se, f"Spearman rho of distance with log P: {low:.2f} to " \
      f"{worst:.2f} over 3 strategies x 2 sizes x 2 probabilities", worst < 0


def _d5(c):
  fractions = []
  for n in (5, 10):
    static = _grid(c, "static", n).to_numpy()
    for s in ("aligning", "moving"):
      f, se = _fraction(_grid(c, s, n).to_numpy() > static)
      fractions.append((f, se, f"{s} {n}: {f:.0%}"))
  worst = min(fractions)
  return worst[0], worst[1], ", ".join(x[2] for x in fractions), worst[0] >= 0.9


def _d6(c):
  ratios, wider, details = [], True, []
  for n in (5, 10):
    m, a = _grid(c, "moving", n).to_numpy(), _grid(c, "aligning", n).to_numpy()
    ratios.append(m.mean() / a.mean())
    level = 0.75 * a.max()
    wider &= (m >= level).sum() >= (a >= level).sum()
    details.append(f"{n} robots: moving/aligning {m.mean() / a.mean():.2f}, cells >= 0.75 x "
                   f"aligning's best: moving {(m >= level).sum()}, aligning {(a >= level).sum()}")
  se = _se_of(c, ("moving",), 10, lambda a, b: a > 0, "distance") / \
      c[(c.strategy == "aligning") & (c.n_robots == 10)].distance.mean()
  ok = all(0.85 <= r <= 1.25 for r in ratios) and wider
  return float(min(ratios)), se, "; ".join(details), ok


def _d7(c):
  m = c[(c.strategy == "moving") & (c.n_robots == 5) & np.isclose(c.p_chain_expl, 0.001)]
  s = c[(c.strategy == "static") & (c.n_robots == 5) & np.isclose(c.p_chain_expl, 0.001)]
  low = float(m.distance.min())
  se = float(m.distance_se.loc[m.distance.idxmin()])
  return low, se, f"static's lowest there {s.distance.min():.0f} cm", \
      low >= 144 and s.distance.min() <= 0.85 * low


def _d8(c):
  """The smallest of the three ratios of grid-mean distance (10 robots / 5), with its SE by the
  delta method from the cells' SEs."""
  ratios, ses = {}, {}
  for s in cfg.STRATEGIES:
    ma, mb = (c[(c.strategy == s) & (c.n_robots == n)].distance.mean() for n in (5, 10))
    se_a, se_b = (_se_of(c, (s,), n, lambda a, b: a > 0, "distance") for n in (5, 10))
    ratios[s] = mb / ma
    ses[s] = ratios[s] * math.sqrt((se_a / ma)**2 + (se_b / mb)**2)
  worst = min(ratios, key=ratios.get)
  return ratios[worst], ses[worst], ", ".join(f"{s} {r:.2f}" for s, r in ratios.items()), \
      all(1.4 <= r <= 2.4 for r in ratios.values())


CLAIMS = (
    Claim("C1", "mean number of chains in about [1, 3] in every cell, static and aligning",
          "share of cells (static, aligning; 5 and 10 robots) with a mean in [0.5, 3.5] >= 95%",
          _c1),
    Claim("C2", "static and aligning give very similar numbers of chains",
          "mean over cells of |static - aligning| <= 0.5 chains", _c2),
    Claim("C3", "most chains (about 3) at P c->e near 0.001 with P e->c near 1 (5 robots)",
          "static and aligning: mean of the cells P e->c >= 0.5, P c->e <= 0.002 within 0.3 of "
          "the grid's largest cell and in [2.3, 3.7]", _c3),
    Claim("C4", "P c->e changes the number of chains only where P e->c is high (5 robots)",
          "chains at P c->e <= 0.005 minus at >= 0.2: >= 0.5 in the rows P e->c >= 0.2, at most "
          "half that in the rows <= 0.005", _c4),
    Claim("C5", "moving: usually at most 2 chains, exactly 1 over a wide area; [1, 2] with 10",
          "5 robots: >= 90% of cells <= 2 and >= 25% within 1 +- 0.25; 10 robots: >= 90% of "
          "cells in [0.75, 2.25]", _c5),
    Claim("C6", "moving: at low values of both probabilities nearly always one chain",
          "5 robots, both P <= 0.005: mean sd of the number of chains <= 0.5, mean in "
          "[0.75, 1.25]", _c6),
    Claim("C7", "the number of chains does not grow with the group size",
          "static and aligning: grid mean with 10 robots minus with 5 <= 0.5, no 10-robot cell "
          "above 3.7", _c7),
    Claim("D1", "range of mean distance, static: 70-160 cm (5), 105-275 cm (10)",
          "lowest and highest cell mean each within 25% of the thesis's", _range(
              "static", {5: (70, 160), 10: (105, 275)})),
    Claim("D2", "range of mean distance, aligning: 90-210 cm (5), 160-390 cm (10)",
          "lowest and highest cell mean each within 25% of the thesis's", _range(
              "aligning", {5: (90, 210), 10: (160, 390)})),
    Claim("D3", "range of mean distance, moving: 90-210 cm (5), 160-420 cm (10)",
          "lowest and highest cell mean each within 25% of the thesis's", _range(
              "moving", {5: (90, 210), 10: (160, 420)})),
    Claim("D4", "distance is larger for smaller values of both probabilities",
          "Spearman rho of the cell means with log P e->c and with log P c->e < 0 for every "
          "strategy and size", _d4),
    Claim("D5", "aligning and moving reach farther than static in every cell",
          ">= 90% of cells, each of aligning and moving against static, 5 and 10 robots", _d5),
    Claim("D6", "aligning and moving reach about the same; moving stays high over a wider range",
          "grid-mean ratio moving/aligning in [0.85, 1.25] and at least as many moving cells "
          "above 0.75 x aligning's best, 5 and 10 robots", _d6),
    Claim("D7", "moving at P c->e = 0.001: >= 160 cm in every cell; static drops to ~120 cm",
          "5 robots: moving's lowest cell at P c->e 0.001 >= 144 cm (160 - 10%), static's "
          "lowest there <= 0.85 x that", _d7),
    Claim("D8", "distance grows about linearly with the number of robots",
          "grid-mean distance with 10 robots / with 5 in [1.4, 2.4] for every strategy", _d8),
)


def score(cells: pd.DataFrame, measure: str = "connected") -> pd.DataFrame:
  """The claims table of one variant's cells (cell_table): id, measured value, SE, detail,
  holds. ``measure``: which distance the D claims read (MEASURES)."""
  require(measure in MEASURES, f"measure must be one of {', '.join(MEASURES)}")
  cells = with_measure(cells, measure)
  rows = []
  for claim in CLAIMS:
    try:
      with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # means of empty slices: untestable
        value, se, detail, holds = claim.fn(cells)
      if not np.isfinite(value):
        raise ValueError
    except (ValueError, ZeroDivisionError, IndexError, KeyError):
      value, se, holds = math.nan, math.nan, False
      detail = "not testable: the design lacks the cells or sizes this claim reads"
    rows.append({"claim": claim.id, "value": float(value), "se": float(se), "detail": detail,
                 "holds": bool(holds), "thesis": claim.thesis, "test": claim.test})
  return pd.DataFrame(rows)


def score_all(cells: pd.DataFrame, measure: str = "connected") -> pd.DataFrame:
  """score() of every variant in ``cells``, stacked with a ``variant`` column (in order)."""
  frames = [score(sub, measure).assign(variant=name)
            for name, sub in cells.groupby("variant", sort=False)]
  return pd.concat(frames, ignore_index=True)


# --- B1: an explorer circling the nest ------------------------------------------------------
def explorer_circle(params: Params = Params(), physics: Physics = Physics(), seeds=range(8),
                    seconds: float = 60.0, settle: float = 10.0):
  """Seconds per full circle of one forward explorer around the nest (thesis: 10-15 s), from
  a scripted start at d_expl from the nest's edge, heading along the circle, default noise;
  P expl->chain is 1e-9, so that it never joins the nest (a misread nest colour may still make
  it lost for a step, as in any trial).

  Returns (mean seconds, SE over seeds, mean orbit radius from the nest centre in m).
  """
  from swarmjax.batch import run_scenario
  from swarmjax.controller import initial_controller
  r = params.r_nest + params.d_expl
  pose = np.array([[r, 0.0, -math.pi / 2]])
  steps = int(round(seconds / params.t_control))
  skip = int(round(settle / params.t_control))
  periods, radii = [], []
  for seed in seeds:
    _, trace = run_scenario(cfg.Setup(1, "moving"), pose, initial_controller(1), steps,
                            seed=int(seed), p_expl_chain=1e-9, params=params, physics=physics)
    xy = trace.pose[skip:, 0, :2]
    angle = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
    rate = abs(angle[-1] - angle[0]) / ((len(angle) - 1) * params.t_control)
    periods.append(2 * math.pi / rate)
    radii.append(float(np.linalg.norm(xy, axis=1).mean()))
  periods = np.array(periods)
  return float(periods.mean()), float(periods.std(ddof=1) / math.sqrt(len(periods))), \
      float(np.mean(radii))


# --- what a calibration folder holds -----------------------------------------------------------
def write_outputs(out_dir: str, cells: pd.DataFrame, measure: str, measured: dict,
                  meta: dict) -> pd.DataFrame:
  """cells.csv, score.csv, score.md and score.png in ``out_dir``; returns the score table.

  measured: variant name -> scenes(); meta: card, commit, seeds, steps.
  """
  cells.to_csv(os.path.join(out_dir, "cells.csv"), index=False)
  scores = score_all(cells, measure)
  scores.to_csv(os.path.join(out_dir, "score.csv"), index=False)
  other = next(m for m in MEASURES if m != measure)
  other_held = score_all(cells, other).groupby("variant")["holds"].sum()
  variants = list(dict.fromkeys(cells["variant"]))
  robots = " and ".join(str(n) for n in sorted(set(cells["n_robots"])))
  lines = ["# Calibration: chain formation against the thesis (section 4.2)", "",
           f"{meta['seeds']} seeds per cell, {meta['steps']:,} steps, {meta['grid']} x "
           f"{meta['grid']} grid, {robots} robots, {cells['strategy'].nunique()} strategies; "
           f"distance measure: `{measure}`; "
           f"ran on {meta['device']} at commit {meta['commit']}. Claims and their tests: "
           f"docs/calibration.md. Deepest overlap: of two bodies in any trial, against the "
           f"{MAX_OVERLAP_M * 1000:g} mm bound.", "",
           f"| variant | claims held | held with the `{other}` measure | B1: s per circle "
           "(thesis 10-15) | B2: circles in 300 s (thesis ~1) | deepest overlap | held |",
           "|---|---|---|---|---|---|---|"]
  for v in variants:
    sub = scores[scores.variant == v]
    if v in measured:
      (t, t_se, radius), (turns, turns_se, _) = measured[v]["B1"], measured[v]["B2"]
      b1, b2 = f"{t:.1f} +- {t_se:.2f} (radius {radius:.2f} m)", f"{turns:.2f} +- {turns_se:.2f}"
    else:
      b1 = b2 = "not measured"
    lines.append(f"| {v} | **{int(sub.holds.sum())}** of {len(sub)} | {int(other_held[v])} | "
                 f"{b1} | {b2} | {overlap_text(cells[cells.variant == v])} | "
                 f"{' '.join(c for c, h in zip(sub.claim, sub.holds) if h)} |")
  for v in variants:
    lines += ["", f"## {v}", "", "| claim | value | SE | holds | detail |", "|---|---|---|---|---|"]
    for row in scores[scores.variant == v].itertuples():
      lines.append(f"| {row.claim} | {row.value:.3g} | {row.se:.2g} | "
                   f"{'yes' if row.holds else 'no'} | {row.detail} |")
  write_text("\n".join(lines) + "\n", os.path.join(out_dir, "score.md"))
  score_figure(scores, os.path.join(out_dir, "score.png"))
  return scores


def score_sweep(sweep_dir: str, out_dir: str, measure: str = "any_lit",
                b1_seeds: int = 8) -> pd.DataFrame:
  """Scores a sweep folder's chain-formation tables as one variant (named after the folder),
  with B1 and B2 measured at the Params and Physics its manifest recorded; writes write_outputs'
  files into ``out_dir`` and returns the score table. Nothing is run but the two scenes."""
  recorded = recorded_metadata(sweep_dir)
  require(recorded is not None, f"{sweep_dir!r} has no sweep.json: not a sweep folder")
  config = SweepConfig.from_json(recorded["config"])
  trials = read_trials(sweep_dir)
  trials = trials[trials["experiment"] == "chain_formation"]
  require(not trials.empty, f"{sweep_dir!r} holds no finished chain-formation table yet")
  require("max_distance_any_m" in trials.columns or measure == "connected",
          f"{sweep_dir!r}'s tables predate the any-lit distance: use --measure connected")
  name = os.path.basename(os.path.normpath(sweep_dir))
  tables = [read_metadata(os.path.join(sweep_dir, f"{sid}.parquet"))
            for sid in sorted(trials["setup_id"].unique())]
  meta = {"seeds": trials["seed"].nunique(), "steps": config.steps,
          "grid": trials["p_expl_chain"].nunique(),
          "commit": ", ".join(sorted({c[:7] for t in tables for c in t.get("commits", ["?"])})),
          "device": ", ".join(sorted({d for t in tables for d in t.get("devices", ["?"])}))}
  measured = {name: scenes(config.params, config.physics, b1_seeds)}
  os.makedirs(out_dir, exist_ok=True)
  return write_outputs(out_dir, cell_table(trials.assign(variant=name)), measure, measured, meta)


def overlap_text(cells: pd.DataFrame) -> str:
  """Deepest overlap per robot count of one variant's cells, flagged beyond MAX_OVERLAP_M."""
  if "max_penetration_mm" not in cells.columns:
    return "not recorded"
  deepest = cells.groupby("n_robots")["max_penetration_mm"].max()
  text = ", ".join(f"{mm:.2f} mm ({n} robots)" for n, mm in deepest.items())
  return text + (" **beyond the bound**" if deepest.max() > MAX_OVERLAP_M * 1000 else "")


def cell_text(value: float) -> str:
  """A claim's value as the score figure prints it: three significant digits (so that 1.39
  against D8's floor of 1.4 does not read as 1.4), whole numbers from 100 up, '-' if untested."""
  if not np.isfinite(value):
    return "-"
  return f"{value:.0f}" if abs(value) >= 100 else f"{value:.3g}"


def score_figure(scores: pd.DataFrame, path: str) -> None:
  """Claims (columns) x variants (rows): green where a claim holds, with the measured value."""
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  variants = list(dict.fromkeys(scores["variant"]))
  claims = [c.id for c in CLAIMS]
  held = np.array([[bool(scores[(scores.variant == v) & (scores.claim == c)].holds.iloc[0])
                    for c in claims] for v in variants])
  fig, ax = plt.subplots(figsize=(1.0 + 0.62 * len(claims), 0.9 + 0.42 * len(variants)),
                         constrained_layout=True)
  ax.imshow(held, cmap=matplotlib.colors.ListedColormap(["#f4a6a6", "#9fd89f"]), vmin=0, vmax=1,
            aspect="auto")
  for i, v in enumerate(variants):
    for j, c in enumerate(claims):
      value = scores[(scores.variant == v) & (scores.claim == c)].value.iloc[0]
      ax.text(j, i, cell_text(value), ha="center", va="center", fontsize=7)
  ax.set_xticks(range(len(claims)), claims)
  ax.set_yticks(range(len(variants)),
                [f"{v} ({int(h.sum())}/{len(claims)})" for v, h in zip(variants, held)])
  ax.set_title("claims that hold (green) per variant; cell text: the measured value")
  fig.savefig(path, dpi=130)
  plt.close(fig)


# --- B2: a lone moving chain of three turning round the nest ------------------------------
def straight_chain(n: int, params: Params = Params()):
  """(pose (n, 3), Controller): n lit members along +x from the nest, each 2 cm beyond d_chain
  of the one before, headings along +y, colours blue-green-red..., the last one CHAIN_LAST."""
  from swarmjax.codes import CHAIN_COLOURS, State
  from swarmjax.controller import Controller
  gap = params.d_chain + 0.02
  x = params.r_nest + gap + np.arange(n) * (params.r_sbot + gap)
  pose = np.stack([x, np.zeros(n), np.full(n, np.pi / 2)], -1)
  state = np.full(n, State.CHAIN_NOT_LAST, np.int32)
  state[-1] = State.CHAIN_LAST
  ctrl = Controller(state=state, colour=np.array([CHAIN_COLOURS[k % 3] for k in range(n)],
                                                 np.int32),
                    positioned=np.ones(n, bool), saved=np.zeros(n, np.int32),
                    anchor=np.array([n, *range(n - 1)], np.int32),
                    join_step=np.arange(n, dtype=np.int32))
  return pose, ctrl


def chain_turns(params: Params = Params(), physics: Physics = Physics(), seeds=range(2),
                seconds: float = 300.0):
  """Circles a lone moving chain of three (no explorers, no joins, no probabilistic leaves)
  makes round the nest in ``seconds`` (thesis, B2: a whole one in five minutes), measured at its
  tail. Returns (mean circles, SE over seeds, members still connected at the end, mean)."""
  from swarmjax.batch import run_scenario
  pose, ctrl = straight_chain(3, params)
  steps = int(round(seconds / params.t_control))
  turns, connected = [], []
  for seed in seeds:
    outcome, trace = run_scenario(cfg.Setup(3, "moving"), pose, ctrl, steps, seed=int(seed),
                                  p_expl_chain=1e-9, p_chain_expl=1e-9, params=params,
                                  physics=physics)
    angle = np.unwrap(np.arctan2(trace.pose[:, -1, 1], trace.pose[:, -1, 0]))
    turns.append(abs(angle[-1] - angle[0]) / (2 * math.pi))
    connected.append(int(outcome.n_connected))
  turns = np.array(turns)
  return float(turns.mean()), float(turns.std(ddof=1) / math.sqrt(len(turns))), \
      float(np.mean(connected))
