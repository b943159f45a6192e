"""Checks a finished sweep folder against the config recorded in it: every setup table holds
each trial of that config exactly once, the values lie in their ranges (a trial's deepest overlap
within the bound, ``config.MAX_OVERLAP_M``), NaN trials are counted,
and ``summary.csv`` is what the tables summarise to. With ``partial``, a sweep in progress is
checked as far as it has run: missing tables, ``.chunks/`` and a missing summary are counted,
not problems.

    swarmjax check results/sweep [--partial]
"""

import dataclasses
import glob
import os
import warnings

import numpy as np
import pandas as pd

from swarmjax.analysis.summary import summarize
from swarmjax.runs import schema
from swarmjax.runs.design import SweepConfig
from swarmjax.runs.storage import (
  normalized_config,
  read_csv_metadata,
  read_metadata,
  readable,
  stored_config,
)
from swarmjax.sim.codes import State
from swarmjax.sim.physics import MAX_OVERLAP_M

TRIAL_KEYS = list(schema.TRIAL_KEYS)


@dataclasses.dataclass
class Report:
  """What ``check_sweep`` found: problems (empty when the folder is sound), counts, and where and
  how long the tables ran (from their metadata: devices and git commits seen, seconds summed)."""

  problems: list = dataclasses.field(default_factory=list)
  n_setups: int = 0
  n_trials: int = 0
  n_nan: int = 0
  n_missing: int = 0
  devices: set = dataclasses.field(default_factory=set)
  commits: set = dataclasses.field(default_factory=set)
  compile_s: float = 0.0
  run_s: float = 0.0

  @property
  def ok(self) -> bool:
    return not self.problems


def check_sweep(out_dir: str, partial: bool = False) -> Report:
  """Reads every table of ``out_dir`` and returns a ``Report`` (``partial``: see the module)."""
  report = Report()
  stored = stored_config(out_dir)
  if stored is None:
    report.problems.append(f"no sweep.json in {out_dir!r}")
    return report
  config = SweepConfig.from_json(stored)
  if os.path.isdir(os.path.join(out_dir, ".chunks")) and not partial:
    report.problems.append("a setup is still in progress (.chunks/ exists): resume the sweep")
  for chunk in sorted(glob.glob(os.path.join(out_dir, ".chunks", "*", "*.parquet"))):
    if not readable(chunk):
      report.problems.append(f"{chunk} cannot be read (cut short?): rerunning the sweep sets it "
                             "aside and computes it again")
  expected = config.trials()
  specs = {spec.setup_id: spec for spec in config.setups()}
  tables = sorted(p[:-len(".parquet")] for p in os.listdir(out_dir) if p.endswith(".parquet"))
  for extra in sorted(set(tables) - set(specs)):
    report.problems.append(f"{extra}.parquet is not a setup of the recorded config")
  frames = []
  for setup_id, spec in specs.items():
    path = os.path.join(out_dir, f"{setup_id}.parquet")
    if not os.path.exists(path):
      report.n_missing += 1
      if not partial:
        report.problems.append(f"{setup_id}: table missing")
      continue
    try:
      meta, frame = read_metadata(path), pd.read_parquet(path)
    except (OSError, ValueError) as error:  # truncated or not a parquet file
      report.problems.append(f"{setup_id}: {path} cannot be read ({error}); delete it and rerun "
                             "the sweep to write it again")
      continue
    if normalized_config(meta.get("config")) != stored:
      report.problems.append(f"{setup_id}: its metadata holds another config than sweep.json")
    if meta.get("setup_id") != setup_id:
      report.problems.append(f"{setup_id}: metadata names setup {meta.get('setup_id')!r}")
    report.devices.update(meta.get("devices", ["unrecorded"]))
    report.commits.update(meta.get("commits", ["unrecorded"]))
    report.compile_s += meta.get("compile_s", 0.0)
    report.run_s += meta.get("run_s", 0.0)
    report.problems += [f"{setup_id}: {p}" for p in _check_table(frame, spec, config, expected)]
    report.n_setups += 1
    report.n_trials += len(frame)
    report.n_nan += int(frame["nan"].sum())
    frames.append(schema.with_added(frame))
  if not (partial and report.n_missing):
    report.problems += _check_summary(out_dir, stored, frames)
  return report


def _check_table(frame: pd.DataFrame, spec, config: SweepConfig, expected: pd.DataFrame):
  """Problems of one setup table (list of strings)."""
  problems = schema.problems(frame)
  frame = schema.with_added(frame)
  if any(c not in frame.columns for c in schema.core()):
    return problems  # the checks below need every core column
  duplicated = int(frame.duplicated(TRIAL_KEYS).sum())
  if duplicated:
    problems.append(f"{duplicated} trial(s) appear more than once")
  merged = expected.merge(frame[TRIAL_KEYS].drop_duplicates(), on=TRIAL_KEYS, how="outer",
                          indicator=True)
  missing = int((merged["_merge"] == "left_only").sum())
  extra = int((merged["_merge"] == "right_only").sum())
  if missing:
    problems.append(f"{missing} trial(s) of the config are missing")
  if extra:
    problems.append(f"{extra} trial(s) are not in the config")
  constant = {"setup_id": spec.setup_id, "experiment": spec.experiment,
              "strategy": spec.strategy, "n_robots": spec.n_robots,
              "failure_rate": spec.failure_rate, "n_obstacles": spec.n_obstacles}
  for column, value in constant.items():
    if not (frame[column] == value).all():
      problems.append(f"column {column} is not {value!r} throughout")
  good = frame[~frame["nan"].astype(bool)]
  # Completion times are float32 step counts times the control period; a trial that succeeds on
  # its last step ends at the horizon itself, which float32 rounding (one part in 10^7) may put
  # just above: allow one part in 10^6.
  horizon = config.steps * config.params.t_control * (1 + 1e-6)
  ranges = {"n_chains": (0, spec.n_robots), "chain_length": (0, spec.n_robots),
            "max_distance_m": (0.0, np.inf), "completion_time_s": (0.0, horizon),
            "prey_found": (0, np.inf),
            "max_penetration_m": (0.0, MAX_OVERLAP_M)}
  for column, (low, high) in ranges.items():
    values = good[column].to_numpy(float)
    bad = int((~np.isfinite(values) | (values < low) | (values > high)).sum())
    if bad:
      problems.append(f"{bad} value(s) of {column} outside [{low}, {high}]")
  wait = good["prey_wait_s"].to_numpy(float)
  bad = int(((wait < 0) | (wait > horizon)).sum())
  if bad:
    problems.append(f"{bad} value(s) of prey_wait_s outside [0, {horizon}]")
  if (np.isnan(wait) != (good["prey_found"].to_numpy() == 0)).any():
    problems.append("prey_wait_s is not empty exactly where no prey was found")
  if not spec.dynamic_prey and (good["prey_found"] != good["success"].astype(int)).any():
    problems.append("a fixed prey found other than once on success")
  finals = good[[f"final_{s.name.lower()}" for s in State]].sum(axis=1)
  if not (finals == spec.n_robots).all():
    problems.append("final state counts do not add up to the robot count")
  if not spec.has_prey and good["success"].any():
    problems.append("success recorded without a prey")
  return problems


def _check_summary(out_dir: str, stored: dict, frames: list):
  path = os.path.join(out_dir, "summary.csv")
  if not os.path.exists(path):
    return ["summary.csv missing"]
  if normalized_config(read_csv_metadata(path).get("config")) != stored:
    return ["summary.csv holds another config than sweep.json"]
  if not frames:
    return []
  written = pd.read_csv(path, comment="#")
  # a summary older than a column the schema added held its old value throughout
  written = written.assign(**{name: value for name, value in schema.ADDED.items()
                              if name not in written.columns})
  with warnings.catch_warnings():
    warnings.simplefilter("ignore", RuntimeWarning)  # NaN trials are counted in the report
    computed = summarize(pd.concat(frames, ignore_index=True))
  keys = ["setup_id", "p_expl_chain", "p_chain_expl"]
  written = written.sort_values(keys).reset_index(drop=True)
  computed = computed.sort_values(keys).reset_index(drop=True)
  computed = computed.drop(columns=[c for c in schema.SUMMARY_ADDED if c not in written.columns])
  if set(written.columns) == set(computed.columns):
    written = written[list(computed.columns)]
  if len(written) != len(computed) or list(written.columns) != list(computed.columns):
    return ["summary.csv does not match the tables (rows or columns differ)"]
  for column in computed.columns:
    a, b = written[column].to_numpy(), computed[column].to_numpy()
    if a.dtype.kind in "fiub" and b.dtype.kind in "fiub":
      same = np.allclose(a.astype(float), b.astype(float), rtol=1e-6, atol=1e-9, equal_nan=True)
    else:
      same = (pd.Series(a).fillna("").astype(str) == pd.Series(b).fillna("").astype(str)).all()
    if not same:
      return [f"summary.csv column {column} does not match the tables"]
  return []
