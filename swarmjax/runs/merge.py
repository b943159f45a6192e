"""Joins the shard folders of one design (``swarmjax sweep --shard I/K``, each a complete sweep
of its seeds) into one sweep folder, as if it had run unsharded: the same tables, row for row
(trials are batch-invariant on a device, so to the bit where the shards ran on the device kind
that an unsharded run would have), its summary and report."""

import os

import pandas as pd

from swarmjax.checks import require
from swarmjax.runs.design import SweepConfig
from swarmjax.runs.schema import read_table
from swarmjax.runs.storage import (
  metadata,
  read_metadata,
  recorded_metadata,
  write_csv,
  write_json,
  write_parquet,
)


def _shard(folder: str) -> tuple:
  recorded = recorded_metadata(folder)
  require(recorded is not None, f"{folder!r} has no sweep.json: not a sweep folder")
  require("shard" in recorded, f"{folder!r} is not a shard (it ran without --shard)")
  return SweepConfig.from_json(recorded["config"]), recorded["shard"]


def merge_shards(shards: list, out_dir: str, report: bool = True) -> SweepConfig:
  """Writes the design the shard folders make up into ``out_dir``; refuses shards of different
  designs, a shard given twice or missing, and a shard with an unfinished setup. Returns the
  merged config."""
  require(len(shards) >= 1, "merge needs at least one shard folder")
  read = [_shard(folder) for folder in shards]
  first, info = read[0]
  count = info["count"]
  design = SweepConfig.from_json({**first.to_json(), "seeds": info["design_seeds"]})
  indices = []
  for folder, (config, shard) in zip(shards, read):
    require(shard["count"] == count and shard["design_seeds"] == info["design_seeds"],
            f"{folder!r} is a shard of another split ({shard['index']}/{shard['count']} of "
            f"{len(shard['design_seeds'])} seeds, not of {count})")
    require(config == design.shard(shard["index"], count),
            f"{folder!r} ran another design than {shards[0]!r} (its config differs beyond its "
            "share of the seeds)")
    indices.append(shard["index"])
  require(sorted(indices) == list(range(count)),
          f"shards {sorted(indices)} of {count}: each of 0..{count - 1} is needed once")
  require(not os.path.exists(os.path.join(out_dir, "sweep.json")),
          f"{out_dir!r} already holds a sweep: merge into a new folder")
  os.makedirs(out_dir, exist_ok=True)
  order = design.trials()
  keys = ["p_expl_chain", "p_chain_expl", "seed"]
  for spec in design.setups():
    paths = [os.path.join(folder, f"{spec.setup_id}.parquet") for folder in shards]
    for path in paths:
      require(os.path.exists(path), f"{path} is missing: finish that shard first")
    metas = [read_metadata(p) for p in paths]
    table = pd.concat([read_table(p) for p in paths], ignore_index=True)
    table = order.merge(table, on=keys, how="left", validate="one_to_one")
    require(len(table) == len(order) and table["setup_id"].notna().all(),
            f"{spec.setup_id}: the shards' tables do not hold every trial of the design once")
    table = table[read_table(paths[0]).columns]
    batches = {b for m in metas for b in (m.get("chunk_batches") or [m.get("batch")])}
    write_parquet(table, os.path.join(out_dir, f"{spec.setup_id}.parquet"), metadata(
        design, setup_id=spec.setup_id, batch=batches.pop() if len(batches) == 1 else None,
        shards=count, compile_s=sum(m["compile_s"] for m in metas),
        run_s=sum(m["run_s"] for m in metas),
        devices=sorted({d for m in metas for d in m.get("devices", [])}),
        commits=sorted({c for m in metas for c in m.get("commits", [])})))
  write_json(metadata(design, merged_from=[os.path.abspath(f) for f in shards]),
             os.path.join(out_dir, "sweep.json"))
  from swarmjax.analysis.summary import summarize
  from swarmjax.runs.storage import read_trials
  write_csv(summarize(read_trials(out_dir)), os.path.join(out_dir, "summary.csv"),
            metadata(design))
  if report:
    from swarmjax.analysis.report import write_report
    write_report(out_dir)
  return design
