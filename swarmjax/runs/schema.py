"""The output schema: every column of the per-trial tables (the sweep's parquet files) with
its dtype, unit and meaning, in the order they are written, and the keys and measures of the
per-cell summary. ``outcome_frame`` builds trial tables through ``conform``, ``check``
validates the tables it reads with ``problems``, and ``summary`` takes its keys and measures
from here. The calibration's chunks carry the same measure and diagnostic columns (built by
``frames.diagnostic_columns``) beside their variant. README ("Trial columns") and docs/model.md
("Diagnostics") describe the same columns; a test holds them to this list.
"""

import dataclasses

import pandas as pd

from swarmjax.sim.codes import State
from swarmjax.sim.controller import Cond


@dataclasses.dataclass(frozen=True)
class Column:
  """One column: ``dtype`` as pandas names it, ``unit`` ("" for counts, codes and flags)."""

  name: str
  dtype: str
  unit: str
  meaning: str


def _states(prefix: str, dtype: str, unit: str, meaning: str):
  return tuple(Column(f"{prefix}_{s.name.lower()}", dtype, unit, f"{meaning} {s.name}")
               for s in State)


SETUP = (
    Column("setup_id", "str", "", "experiment-strategy-robots[-prey label] (design.setup_id)"),
    Column("experiment", "str", "", "a name of design.EXPERIMENTS"),
    Column("strategy", "str", "", "a row of config.STRATEGY_TERMS"),
    Column("n_robots", "int64", "", "robots in the trial"),
    Column("prey_distance_cm", "float64", "cm", "the prey's label; empty without a prey"),
    Column("failure_rate", "float64", "1/s", "robot failures per robot and second (0: none)"),
    Column("n_obstacles", "int64", "", "static obstacles in the trial (0: the empty plane)"),
)
# Columns a table written before they existed lacks, and what such a table held: setup columns
# a constant, measures a function of the table (its prey was the thesis's, found on success).
ADDED = {"failure_rate": 0.0, "n_obstacles": 0}
# Diagnostics a table written before them lacks: read empty, where the table has diagnostics.
DIAGNOSTICS_ADDED = {"chain_length_max", "needed_chain_s", "chains_mean", "chains_started",
                     "directions_reached"}
DERIVED = {"prey_found": lambda t: t["success"].astype("int32"),
           "prey_wait_s": lambda t: t["completion_time_s"].where(t["success"].astype(bool))}
PAIR = (
    Column("p_expl_chain", "float64", "", "P explorer -> chain-member"),
    Column("p_chain_expl", "float64", "", "P chain-member -> explorer"),
)
MEASURES = (
    Column("n_chains", "int32", "", "blue members that perceive the nest, at the end"),
    Column("max_distance_m", "float32", "m",
           "nest centre to the farthest connected member, at the end (0: none)"),
    Column("chain_length", "int32", "", "members of the longest connected chain, at the end"),
    Column("success", "bool", "", "a connected member perceived the prey"),
    Column("completion_time_s", "float32", "s", "first time one did; the horizon when never"),
    Column("prey_found", "int32", "", "prey connected to the nest (a fixed prey: 1 on success)"),
    Column("prey_wait_s", "float32", "s",
           "mean time from a found prey's appearance to its connection; empty when none"),
    Column("max_penetration_m", "float32", "m", "deepest overlap of two bodies in the trial"),
    Column("nan", "bool", "", "the physics produced NaN"),
    Column("placement_failed", "bool", "", "no overlap-free start was found"),
)
# Diagnostics of the chains' course (float32 so that a table older than them reads them empty).
CHAIN_DIAGNOSTICS = (
    Column("chain_length_max", "float32", "", "members of the longest connected chain at any step"),
    Column("needed_chain_s", "float32", "s",
           "first time a connected chain had the members the prey's distance needs; the horizon "
           "when not before the end; empty without a prey"),
    Column("chains_mean", "float32", "", "chains (as n_chains), averaged over the steps"),
    Column("chains_started", "float32", "", "times a robot took its place as a first member"),
    Column("directions_reached", "float32", "",
           "share of 36 points round the nest at the prey's distance that a connected member had "
           "within camera range at some step; empty without a prey"),
)
DIAGNOSTICS = (
    Column("max_distance_any_m", "float32", "m", "nest centre to the farthest lit member"),
    Column("n_lit", "int32", "", "lit members at the end"),
    Column("n_connected", "int32", "", "lit members linked to the nest at the end"),
    Column("lit_mean", "float32", "", "lit members, averaged over the steps"),
    Column("connected_mean", "float32", "", "connected members, averaged over the steps"),
    Column("link_breaks", "int32", "",
           "times a connected member lost its connection while staying lit"),
) + CHAIN_DIAGNOSTICS + _states("time", "float32", "", "fraction of robot-time in state") + tuple(
    Column(f"changes_{c.name.lower()}", "int32", "", f"state changes fired by condition {c.name}")
    for c in Cond)

TRIAL = (SETUP + (Column("prey_distance_m", "float64", "m",
                         "nest edge to prey edge; empty without a prey"),)
         + PAIR + (Column("seed", "int64", "", "the trial's seed"),) + MEASURES
         + _states("final", "int32", "", "robots at the end in state") + DIAGNOSTICS)
TRIAL_KEYS = ("p_expl_chain", "p_chain_expl", "seed")  # one trial of a setup table

# The summary: one row per (setup, pair); the mean and sd over the seeds of each of these.
SUMMARY_MEANS = ("n_chains", "max_distance_m", "chain_length", "completion_time_s", "prey_found")
# Summary columns a summary written before they existed lacks (``check`` compares without them).
SUMMARY_ADDED = ("prey_found_mean", "prey_found_sd")


def names(columns) -> list:
  return [c.name for c in columns]


def conform(frame: pd.DataFrame) -> pd.DataFrame:
  """``frame`` with exactly the TRIAL columns, in their order and dtypes; a missing or extra
  column is an error (a programming one: the code that builds the frame and the schema
  disagree)."""
  want = names(TRIAL)
  if set(frame.columns) != set(want):
    raise ValueError(f"columns differ from the schema: missing {sorted(set(want) - set(frame))},"
                     f" extra {sorted(set(frame) - set(want))}")
  return frame[want].astype({c.name: c.dtype for c in TRIAL if c.dtype != "str"})


def _dtype_is(series: pd.Series, dtype: str) -> bool:
  if dtype == "str":  # pandas 3's string dtype; object columns of str before it
    return pd.api.types.is_string_dtype(series.dtype) or series.dtype == object
  return str(series.dtype) == dtype


def with_added(frame: pd.DataFrame) -> pd.DataFrame:
  """A table read back from disk with the ``ADDED`` and ``DERIVED`` columns it predates filled
  in, and where it has the other diagnostics the DIAGNOSTICS_ADDED, empty, in their places (a
  table written before robot failures ran without any)."""
  older_diagnostics = set(names(DIAGNOSTICS)) - DIAGNOSTICS_ADDED
  fill = {**ADDED, **({name: float("nan") for name in DIAGNOSTICS_ADDED}
                      if older_diagnostics & set(frame.columns) else {})}
  missing = [c for c in TRIAL if c.name in {**fill, **DERIVED} and c.name not in frame.columns]
  if not missing:
    return frame
  frame = frame.assign(**{c.name: (pd.Series(fill[c.name], frame.index, c.dtype)
                                   if c.name in fill else DERIVED[c.name](frame).astype(c.dtype))
                          for c in missing})
  order = [c.name for c in TRIAL if c.name in frame.columns]
  return frame[order + [c for c in frame.columns if c not in order]]


def needed_in_time(needed_chain_s, horizon: float):
  """Where a trial's chain had the members its prey needs before the ``horizon`` (s), from the
  float32 ``needed_chain_s`` (which holds the horizon for "not before the end"), with a margin of
  1e-4 of the horizon for its rounding."""
  return needed_chain_s < horizon * (1 - 1e-4)


def read_table(path: str) -> pd.DataFrame:
  """A trial table from its parquet file, ``with_added``."""
  return with_added(pd.read_parquet(path))


def problems(frame: pd.DataFrame) -> list:
  """What in a trial table read back from disk departs from the schema (list of strings). The
  diagnostics are all there or all absent: tables written before they existed (results/sweep-v1)
  lack them; so are the DIAGNOSTICS_ADDED among themselves (a table may predate them alone); an
  ``ADDED`` or ``DERIVED`` column may be absent (a table older than it)."""
  found = []
  have = set(frame.columns)
  diagnostics = names(DIAGNOSTICS)
  optional = {*ADDED, *DERIVED} | (set() if have & DIAGNOSTICS_ADDED else DIAGNOSTICS_ADDED)
  required = [c for c in TRIAL if (c.name not in diagnostics or have & set(diagnostics))
              and (c.name not in optional or c.name in have)]
  missing = [c.name for c in required if c.name not in have]
  known = set(names(TRIAL))
  extra = [name for name in frame.columns if name not in known]
  if missing:
    found.append(f"columns missing: {', '.join(missing)}")
  if extra:
    found.append(f"columns not in the schema: {', '.join(extra)}")
  for c in required:
    if c.name in have and not _dtype_is(frame[c.name], c.dtype):
      found.append(f"column {c.name} is {frame[c.name].dtype}, the schema says {c.dtype}")
  return found


def core() -> list:
  """The names of the TRIAL columns every trial table has (all but the diagnostics)."""
  return [c.name for c in TRIAL if c not in DIAGNOSTICS]
