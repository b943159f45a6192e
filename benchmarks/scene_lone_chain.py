"""A lone straight chain from the nest, no explorers (P expl->chain 1e-9, P chain->expl 1e-9: no
join, no probabilistic leave), default noise: does it keep its links? Prints, per strategy,
chain length and seed: merges (condition 3 firing), link breaks, members connected and lit at
the end, and the angle the tail swept round the nest (clockwise negative).

    python benchmarks/scene_lone_chain.py --members 6 9 --seconds 300 --seeds 2 \
        [--param g_mp_last=0.7]
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

import swarmjax as sj  # noqa: E402
from swarmjax.calibration import straight_chain  # noqa: E402
from swarmjax.controller import Cond  # noqa: E402


def main() -> None:
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--members", type=int, nargs="+", default=[6, 9])
  ap.add_argument("--strategies", nargs="+", default=["moving", "aligning"])
  ap.add_argument("--seconds", type=float, default=300.0)
  ap.add_argument("--seeds", type=int, default=2)
  ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                  help="a Params override, e.g. g_mp_last=0.7")
  args = ap.parse_args()
  params = sj.Params(**{k: float(v) for k, v in (p.split("=") for p in args.param)})
  steps = int(round(args.seconds / params.t_control))
  print("members strategy seed merges link_breaks connected lit tail_sweep_deg")
  for n in args.members:
    pose, ctrl = straight_chain(n, params)
    for strategy in args.strategies:
      for seed in range(args.seeds):
        outcome, trace = sj.run_scenario(sj.Setup(n, strategy), pose, ctrl, steps, seed=seed,
                                         p_expl_chain=1e-9, p_chain_expl=1e-9, params=params)
        tail = np.unwrap(np.arctan2(trace.pose[:, -1, 1], trace.pose[:, -1, 0]))
        print(n, strategy, seed, int(outcome.transitions[Cond.MERGE]), int(outcome.link_breaks),
              int(outcome.n_connected), int(outcome.n_lit),
              round(float(np.degrees(tail[-1] - tail[0]))), flush=True)


if __name__ == "__main__":
  main()
