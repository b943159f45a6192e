"""How bent are chains born, and how far do first members wander (docs/calibration.md, "Where
joins bend chains")? Traced trials of 5 robots at P chain->expl 0.001: for every join to a
chain's first member, the angle between nest -> first member and first member -> joiner when the
joiner lights up; for every first member, the sum of its angular steps round the nest while lit.

    python benchmarks/join_bend.py [--seeds 8] [--steps 3000] [--p-expl-chain 1.0 0.01]
        [--strategies static aligning] [--model k=v ...]
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np  # noqa: E402

import swarmjax as sj  # noqa: E402
from benchmarks.chain_events import ROW  # noqa: E402
from swarmjax.batch import run_batch  # noqa: E402
from swarmjax.cli import parse_overrides  # noqa: E402
from swarmjax.controller import Cond  # noqa: E402


def bends_and_travel(trace, n: int):
  """(bends in degrees of every join to a first member, travel in degrees per 100 s lit of every
  first member lit for more than 10 s) over a batch's trace."""
  pose, anchor, lit = trace.pose, trace.ctrl.anchor, trace.ctrl.positioned
  bends, travel = [], []
  for b in range(pose.shape[0]):
    for t, i in zip(*np.nonzero(trace.row[b] == ROW[Cond.REACHED])):
      a = anchor[b, t, i]
      if a < n and anchor[b, t, a] == n:  # the joiner's member was joined to the nest
        head, joiner = pose[b, t, a, :2], pose[b, t, i, :2]
        c = head @ (joiner - head) / np.linalg.norm(head) / np.linalg.norm(joiner - head)
        bends.append(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
    for i in range(n):
      first = lit[b, :, i] & (anchor[b, :, i] == n)
      angle = np.unwrap(np.arctan2(pose[b, :, i, 1], pose[b, :, i, 0]))
      steps = np.abs(np.diff(angle))[first[1:] & first[:-1]]
      if steps.size > 100:
        travel.append(np.degrees(steps.sum()) / (steps.size / 1000))
  return np.array(bends), np.array(travel)


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
  parser.add_argument("--seeds", type=int, default=8)
  parser.add_argument("--steps", type=int, default=3000)
  parser.add_argument("--p-expl-chain", type=float, nargs="+", default=[1.0, 0.01])
  parser.add_argument("--strategies", nargs="+", default=["static", "aligning"])
  parser.add_argument("--model", action="append", metavar="NAME=VALUE")
  args = parser.parse_args(argv)
  model = sj.Model(**parse_overrides(args.model, sj.Model, "model"))
  n = 5
  for p_ec in args.p_expl_chain:
    for strategy in args.strategies:
      outcome, trace = run_batch(sj.Setup(n, strategy), np.arange(args.seeds), p_ec, 0.001,
                                 args.steps, record=True, model=model)
      bends, travel = bends_and_travel(trace, n)
      print(f"P e->c {p_ec:g}, {strategy}: {bends.size} joins to a first member, bend "
            f"{bends.mean():.0f} degrees on average, {np.mean(bends > 60):.0%} beyond 60; first "
            f"members travel {travel.mean():.1f} +- {travel.std() / np.sqrt(travel.size):.1f} "
            f"degrees per 100 s lit ({travel.size}); chains at the end "
            f"{outcome.n_chains.mean():.2f}", flush=True)


if __name__ == "__main__":
  main()
