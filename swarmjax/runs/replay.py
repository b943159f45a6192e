"""One trial of a sweep folder run again alone, at the batch size its chunk ran with: on the
device that ran it, the replayed row equals the recorded one to the bit (chunks.auto_batch says
why), and its trace can be drawn."""

import os

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd

from swarmjax.checks import require
from swarmjax.runs.chunks import Segmented
from swarmjax.runs.design import SEGMENT_STEPS, SweepConfig
from swarmjax.runs.frames import outcome_frame
from swarmjax.runs.schema import DIAGNOSTICS_ADDED, with_added
from swarmjax.runs.storage import read_metadata, recorded_metadata
from swarmjax.sim.batch import compiled_batch, compiled_segments, validate_batch
from swarmjax.sim.knobs import knobs


def recorded_trial(out_dir: str, setup_id: str, p_expl_chain: float, p_chain_expl: float,
                   seed: int) -> tuple:
  """(config, setup spec, recorded row, batch size its chunk ran with or None) of one trial."""
  recorded = recorded_metadata(out_dir)
  require(recorded is not None, f"{out_dir!r} has no sweep.json: not a sweep folder")
  config = SweepConfig.from_json(recorded["config"])
  specs = {spec.setup_id: spec for spec in config.setups()}
  require(setup_id in specs, f"{out_dir!r} has no setup {setup_id!r}; it has "
          f"{', '.join(specs)}")
  path = os.path.join(out_dir, f"{setup_id}.parquet")
  require(os.path.exists(path), f"{path} is not written yet (the setup is unfinished)")
  raw, meta = pd.read_parquet(path), read_metadata(path)
  table = with_added(raw)
  hit = np.flatnonzero(np.isclose(table.p_expl_chain, p_expl_chain, rtol=1e-9, atol=0)
                       & np.isclose(table.p_chain_expl, p_chain_expl, rtol=1e-9, atol=0)
                       & (table.seed == seed))
  require(len(hit) == 1, f"{path} has no trial at P expl->chain {p_expl_chain:g}, P chain->expl "
          f"{p_chain_expl:g}, seed {seed}")
  batches = meta.get("chunk_batches")
  batch = meta.get("batch") or (batches[hit[0] // meta["chunk"]] if batches else None)
  # a diagnostic the table predates is not compared: it reads empty, the replay computes it
  predated = [c for c in DIAGNOSTICS_ADDED if c not in raw.columns]
  return config, specs[setup_id], table.iloc[hit[0]].drop(labels=predated), batch


def replay(out_dir: str, setup_id: str, p_expl_chain: float, p_chain_expl: float, seed: int,
           batch=None, record: bool = False) -> tuple:
  """(recorded row, replayed row (the recorded row's columns), trace of the trial or None, batch
  size used). ``batch``: the
  size to run at where the table does not record it (tables written before batches were fixed
  cannot be replayed to the bit)."""
  config, spec, row, recorded_batch = recorded_trial(out_dir, setup_id, p_expl_chain,
                                                     p_chain_expl, seed)
  size = recorded_batch or batch or 1
  setup = spec.setup()
  seeds, p_ec, p_ce = validate_batch(setup, config.params, np.full(size, seed),
                                     np.full(size, p_expl_chain), np.full(size, p_chain_expl),
                                     config.steps)
  k = jax.tree_util.tree_map(jnp.asarray, knobs([spec.strategy] * size, config.model, p_ec, p_ce,
                                                 spec.failure_rate))
  mjx_model = compiled_segments(setup, config.params, config.physics, config.steps)[0]
  seeds = jnp.asarray(seeds)
  program = Segmented(setup, config.params, config.physics, config.steps, SEGMENT_STEPS,
                      mjx_model, seeds, k)
  outcome = program(mjx_model, seeds, k, lambda done, seconds: True)
  outcome = jax.tree_util.tree_map(lambda x: np.asarray(x)[:1], outcome)
  again = outcome_frame(setup, [row.seed], [row.p_expl_chain], [row.p_chain_expl], outcome,
                        prey_label_cm=spec.prey_label_cm, experiment=spec.experiment,
                        failure_rate=spec.failure_rate).iloc[0][row.index]
  trace = None
  if record:
    mjx_model, traced = compiled_batch(setup, config.params, config.physics, config.steps,
                                       record=True)
    _, trace = traced(mjx_model, seeds[:1], jax.tree_util.tree_map(
        lambda x: x[:1], k))
    trace = jax.tree_util.tree_map(lambda x: np.asarray(x)[0], trace)
  return row, again, trace, size


def differences(recorded: pd.Series, again: pd.Series) -> list:
  """(column, recorded, replayed) for every column where the two rows differ (NaN equals NaN)."""
  out = []
  for column in recorded.index:
    a, b = recorded[column], again[column]
    same = bool(a == b) or bool(pd.isna(a) and pd.isna(b))
    if not same:
      out.append((column, a, b))
  return out
