"""A lone straight chain from the nest, no explorers (P expl->chain 1e-9, P chain->expl 1e-9: no
join, no probabilistic leave), default noise: does it keep its links? Prints, per strategy,
chain length and seed: merges (condition 3 firing), link breaks, members connected and lit at
the end, and the angle the tail swept round the nest (clockwise negative).

    python benchmarks/scene_lone_chain.py --members 6 9 --seconds 300 --seeds 2
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

import swarmjax as sj  # noqa: E402
from swarmjax.codes import CHAIN_COLOURS, State  # noqa: E402
from swarmjax.controller import Cond, Controller  # noqa: E402


def straight_chain(n: int, params: sj.Params):
  """(pose (n, 3), Controller): n lit members along +x, each 2 cm beyond d_chain of the one
  before (the first of the nest), headings along +y, the last one CHAIN_LAST."""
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


def main() -> None:
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--members", type=int, nargs="+", default=[6, 9])
  ap.add_argument("--strategies", nargs="+", default=["moving", "aligning"])
  ap.add_argument("--seconds", type=float, default=300.0)
  ap.add_argument("--seeds", type=int, default=2)
  args = ap.parse_args()
  params = sj.Params()
  steps = int(round(args.seconds / params.t_control))
  print("members strategy seed merges link_breaks connected lit tail_sweep_deg")
  for n in args.members:
    pose, ctrl = straight_chain(n, params)
    for strategy in args.strategies:
      for seed in range(args.seeds):
        outcome, trace = sj.run_scenario(sj.Setup(n, strategy), pose, ctrl, steps, seed=seed,
                                         p_expl_chain=1e-9, p_chain_expl=1e-9)
        tail = np.unwrap(np.arctan2(trace.pose[:, -1, 1], trace.pose[:, -1, 0]))
        print(n, strategy, seed, int(outcome.transitions[Cond.MERGE]), int(outcome.link_breaks),
              int(outcome.n_connected), int(outcome.n_lit),
              round(float(np.degrees(tail[-1] - tail[0]))), flush=True)


if __name__ == "__main__":
  main()
