"""Does a chain's first member aligning with the nest consolidate aligning's chains (C2-C4)?
Static, aligning and moving at C3's corner (5 robots, P e->c 1, P c->e 0.001, 1,000 s), each
with ``Model.head_align`` ``with_nest`` (the default) and ``never``, in one batch, the same seeds.

    python benchmarks/head_align.py [SEEDS] [P_CHAIN_EXPL] [P_EXPL_CHAIN]   # 16, 0.001, 1.0

Prints per strategy and reading the means of chains, chain length, the largest distance (any
lit and connected), lit robots and state changes, and the SEs of chains and distance.
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import swarmjax as sj  # noqa: E402
from swarmjax.batch import outcome_frame, run_batch  # noqa: E402

READINGS = ("with_nest", "never")
STRATEGIES = ("static", "aligning", "moving")


def main(seeds=16, p_chain_expl=0.001, p_expl_chain=1.0):
  rows = [(s, r) for r in READINGS for s in STRATEGIES]
  strategy = np.repeat([s for s, _ in rows], seeds)
  reading = np.repeat([r for _, r in rows], seeds)
  seed = np.tile(np.arange(seeds), len(rows))
  setup = sj.Setup(5, "aligning", None)
  out = run_batch(setup, seed, p_expl_chain, p_chain_expl, 10_000, strategies=list(strategy),
                  model=[sj.Model(head_align=r) for r in reading])
  f = outcome_frame(setup, seed, p_expl_chain, p_chain_expl, out)
  f["variant"] = [f"{s} {r}" for s, r in zip(strategy, reading)]
  by = f.groupby("variant", sort=False)
  res = by[["n_chains", "chain_length", "max_distance_any_m", "max_distance_m", "n_lit",
            "changes_merge", "changes_leave", "changes_next", "changes_reached",
            "link_breaks"]].mean().round(2)
  res["chains_se"] = by["n_chains"].sem().round(2)
  res["distance_se"] = by["max_distance_any_m"].sem().round(3)
  pd.set_option("display.width", 250)
  print(f"P e->c {p_expl_chain}, P c->e {p_chain_expl}, {seeds} seeds")
  print(res.T.to_string())


if __name__ == "__main__":
  a = sys.argv[1:]
  main(int(a[0]) if a else 16, *(float(x) for x in a[1:3]))
