"""Which of aligning's behaviour terms merges its chains (C2-C4)? Strategy rows with one term
switched off at a time (config.STRATEGY_TERMS, registered here for the run only), at C3's corner.

    python benchmarks/aligning_terms.py [SEEDS] [STEPS]   # default 16 seeds, 10,000 steps

5 robots, P e->c 1, P c->e 0.001, default model; prints each row's means (chains, chain length,
largest distance, lit and connected robots, state changes by condition) and the SE of chains,
and writes the trials as CSV to /tmp.
"""
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import swarmjax as sj  # noqa: E402
from swarmjax import config as cfg  # noqa: E402
from swarmjax.batch import outcome_frame, run_batch  # noqa: E402

T = cfg.STRATEGY_TERMS
ROWS = {"static": T["static"], "aligning": T["aligning"],
        "al_nomerge": dict(T["aligning"], merge=0.0),
        "al_nomerge_noalign": dict(T["aligning"], merge=0.0, align=0.0),
        "al_nomerge_noavoid": dict(T["aligning"], merge=0.0, avoid=0.0),
        "al_adjust_only": dict(T["aligning"], merge=0.0, align=0.0, avoid=0.0)}


def main(seeds=16, steps=10_000):
  T.update(ROWS)
  names = list(ROWS)
  strategy = np.repeat(names, seeds)
  seed = np.tile(np.arange(seeds), len(names))
  setup = sj.Setup(5, "aligning", None)
  t0 = time.time()
  out = run_batch(setup, seed, 1.0, 0.001, steps, strategies=list(strategy))
  f = outcome_frame(setup, seed, 1.0, 0.001, out)
  f["variant"] = strategy
  f.to_csv(f"/tmp/aligning_terms_{seeds}_{steps}.csv", index=False)
  cols = (["n_chains", "chain_length", "max_distance_m", "n_lit", "n_connected"]
          + [c for c in f if c.startswith("changes_")])
  by = f.groupby("variant", sort=False)
  res = by[cols].mean().round(2)
  res["chains_se"] = by["n_chains"].sem().round(2)
  pd.set_option("display.width", 250)
  print(res.T.to_string())
  print(f"{time.time() - t0:.0f} s")


if __name__ == "__main__":
  main(*(int(a) for a in sys.argv[1:3]))
