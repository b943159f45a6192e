"""The calibration's runs: its trials as tasks of the one chunk runner (swarmjax.runs.chunks),
resumable from the calibration folder (``chunks/`` and ``goal-chunks/``, one folder a task)."""

import glob
import json
import os

import jax
import numpy as np
import pandas as pd

from swarmjax.calibration.goal import GOAL_ROBOTS, GOAL_SETUPS
from swarmjax.calibration.variants import CalibrationConfig
from swarmjax.checks import require
from swarmjax.runs.chunks import Task, chunks_done, read_chunks, run_tasks
from swarmjax.runs.frames import diagnostic_columns
from swarmjax.runs.progress import Deadline, Progress
from swarmjax.runs.records import as_recorded, to_json
from swarmjax.runs.storage import git_commit, write_json
from swarmjax.sim.model import Model
from swarmjax.sim.physics import Physics
from swarmjax.sim.setup import Setup


def normalized(record: dict) -> dict:
  """``record`` (a manifest, its config under "config" or at the top) with the ``Physics`` and
  ``Model`` fields it predates filled in as the code that wrote it ran (runs.records): a folder
  written before a field existed resumes rather than being refused."""
  config = dict(record.get("config", record))
  if "physics" in config:
    config["physics"] = to_json(as_recorded(Physics, config["physics"]))
  if "variants" in config:
    config["variants"] = [{**v, "model": to_json(as_recorded(Model, v["model"]))}
                          for v in config["variants"]]
  return {**record, "config": config} if "config" in record else config


def own_folder(manifest: str, record: dict) -> None:
  """Claims a folder for ``record`` through its manifest: writes it the first time, and refuses
  a folder whose manifest records anything else (its chunks would not be this run's)."""
  if os.path.exists(manifest):
    with open(manifest) as f:
      require(normalized(json.load(f)) == normalized(record),
              f"{os.path.dirname(manifest)!r} holds a calibration with "
              f"another config ({os.path.basename(manifest)}); use another folder")
  else:
    write_json(record, manifest)


def recorded_config(out_dir: str) -> CalibrationConfig:
  """The config a calibration folder recorded, read as it ran."""
  with open(os.path.join(out_dir, "calibration.json")) as f:
    return CalibrationConfig.from_json(json.load(f)["config"])


def _device() -> str:
  return f"{jax.device_count()} x {jax.devices()[0].device_kind}"


def _run(tasks, config: CalibrationConfig, chunk, batch, progress: bool) -> pd.DataFrame:
  """Runs the tasks' missing chunks; returns every trial of the tasks, in their order."""
  bar = Progress(sum(len(t.rows) for t in tasks), enabled=progress,
                 compiles=len({t.program for t in tasks}))
  run_tasks(tasks, config.physics, config.steps, bar, Deadline(None), chunk, batch=batch)
  frames = []
  for task in tasks:
    paths = chunks_done(task)
    require(paths is not None, f"{task.chunk_dir} is missing chunks after the run")
    frames.append(read_chunks(paths)[0])
  return pd.concat(frames, ignore_index=True)


def run_calibration(config: CalibrationConfig, out_dir: str, chunk=None,
                    progress: bool = True, batch=None) -> pd.DataFrame:
  """Runs (or resumes) every chain-formation trial of ``config`` into ``out_dir``; returns all
  trials. A folder made with another config is refused."""
  os.makedirs(os.path.join(out_dir, "chunks"), exist_ok=True)
  own_folder(os.path.join(out_dir, "calibration.json"), {"config": config.to_json()})
  device, commit = _device(), git_commit()
  tasks = []
  for g, (params, variants) in enumerate(config.groups().items()):
    rows = config.trials(variants)
    for n in config.robots:
      def frame(part, outcome, n=n):
        return part.reset_index(drop=True).assign(
            n_robots=n, n_chains=outcome.n_chains, max_distance_m=outcome.max_distance,
            chain_length=outcome.chain_length, nan=outcome.nan,
            max_penetration_m=outcome.max_penetration, **diagnostic_columns(outcome),
            device=device, commit=commit)

      tasks.append(Task(f"g{g}-n{n}", Setup(n, None), params, rows,
                        {v.name: v.model for v in variants},
                        os.path.join(out_dir, "chunks", f"g{g}-n{n}"), frame))
  return _run(tasks, config, chunk, batch, progress)


def run_goal_cells(config: CalibrationConfig, out_dir: str, seeds: tuple, chunk=None,
                   progress: bool = True, batch=None) -> pd.DataFrame:
  """Goal search (GOAL_SETUPS on the config's grid, ``seeds``) for every variant of ``config``, one
  task per parameter group and setup, resumable from ``out_dir/goal-chunks``. Returns one row per
  trial: variant, strategy, prey label, pair, seed, success, completion time, nan, device and
  two of the chains' diagnostics (directions_reached, needed_chain_s).
  ``out_dir/goal.json`` records what the chunks hold (a folder holding other ones is refused)."""
  os.makedirs(os.path.join(out_dir, "goal-chunks"), exist_ok=True)
  recorded = config.to_json()
  own_folder(os.path.join(out_dir, "goal.json"), {
      **{k: recorded[k] for k in ("variants", "grid", "steps", "params", "physics")},
      "goal_seeds": list(seeds)})
  device = _device()
  tasks = []
  for g, (params, variants) in enumerate(config.groups().items()):
    for strategy, label in GOAL_SETUPS:
      rows = pd.DataFrame([(v.name, strategy, label, a, b, seed) for v in variants
                           for a in config.grid for b in config.grid for seed in seeds],
                          columns=["variant", "strategy", "prey_distance_cm", "p_expl_chain",
                                   "p_chain_expl", "seed"])

      def frame(part, outcome):
        return part.reset_index(drop=True).assign(
            success=np.asarray(outcome.success).astype(bool),
            completion_time_s=outcome.completion_time, nan=outcome.nan, device=device,
            directions_reached=outcome.directions_reached,
            needed_chain_s=outcome.needed_chain_time)

      setup = Setup(GOAL_ROBOTS, None, params.prey_distance_for_label(label))
      tasks.append(Task(f"g{g}-{strategy}-d{label}", setup, params, rows,
                        {v.name: v.model for v in variants},
                        os.path.join(out_dir, "goal-chunks", f"g{g}-{strategy}-d{label}"), frame))
  return _run(tasks, config, chunk, batch, progress)


def read_goal_chunks(out_dir: str):
  """The goal-search trials a calibration folder's goal chunks hold (None without any)."""
  paths = sorted(glob.glob(os.path.join(out_dir, "goal-chunks", "*", "*.parquet")))
  return pd.concat(map(pd.read_parquet, paths), ignore_index=True) if paths else None


def read_calibration_chunks(out_dir: str) -> pd.DataFrame:
  """Every trial a calibration folder's chunks hold (finished or not), and a ``complete``
  column: whether the trial's variant has chunks for every robot count the folder ran."""
  paths = sorted(glob.glob(os.path.join(out_dir, "chunks", "*", "*.parquet")))
  require(paths, f"{out_dir!r} holds no calibration chunks")
  trials = pd.concat([pd.read_parquet(p) for p in paths], ignore_index=True)
  counts = trials.groupby("variant")["n_robots"].nunique()
  return trials.assign(complete=trials["variant"].map(counts == trials["n_robots"].nunique()))
