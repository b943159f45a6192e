"""Two chains side by side from the nest, by default no explorers (P expl->chain and P
chain->expl 1e-9: no join, no probabilistic leave): do aligning's terms pull them together
(C2-C4)? Two chains of ``--members`` lit members each, their heads ``--apart`` degrees apart round
the nest, and ``--explorers`` forward explorers on the explorers' orbit opposite them, joining
and leaving with ``--p`` (P expl->chain, P chain->expl); prints, per strategy, separation and
seed: merges (condition 3), heads (blue members that see the nest) at the end, the heads' angle
apart at the end, and the smallest angle apart on the way.

    python benchmarks/scene_two_chains.py --apart 60 90 --seconds 200 --seeds 2 \
        [--strategies aligning static] [--model align_next=beyond] [--explorers 1 --p 1 0.001]
"""

import argparse
import dataclasses
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402
import numpy as np  # noqa: E402

import swarmjax as sj  # noqa: E402
from swarmjax.calibration import straight_chain  # noqa: E402
from swarmjax.controller import Controller, Cond, initial_controller  # noqa: E402


def two_chains(members: int, apart_deg: float, params: sj.Params):
  """(pose (2m, 3), Controller): two straight chains of ``members`` from the nest, rotated
  +-apart/2 about it; scene indices 0..m-1 the first chain, m..2m-1 the second."""
  pose, ctrl = straight_chain(members, params)
  poses = []
  for sign in (1, -1):
    a = sign * np.radians(apart_deg) / 2
    c, s = np.cos(a), np.sin(a)
    p = pose.copy()
    p[:, 0], p[:, 1] = c * pose[:, 0] - s * pose[:, 1], s * pose[:, 0] + c * pose[:, 1]
    p[:, 2] = pose[:, 2] + a
    poses.append(p)
  n = 2 * members
  anchor = np.concatenate([np.array([n, *range(members - 1)]),
                           np.array([n, *range(members, n - 1)])]).astype(np.int32)
  both = dataclasses.replace(concat(ctrl, ctrl), anchor=anchor,
                             join_step=np.arange(n, dtype=np.int32))
  return np.concatenate(poses), both


def concat(*ctrls) -> Controller:
  """One Controller of the robots of several, in order (every register concatenated)."""
  return jax.tree_util.tree_map(lambda *a: np.concatenate([np.asarray(x) for x in a]), *ctrls)


def with_explorers(pose, ctrl, k: int, params: sj.Params):
  """(pose, Controller) with ``k`` forward explorers appended on the explorers' orbit (d_expl
  from the nest's rim) round the far side of the nest, heading along the orbit; the chains'
  anchors to the nest are renumbered to the new robot count."""
  if not k:
    return pose, ctrl
  n = len(pose)
  r = params.r_nest + params.d_expl + params.r_sbot
  a = np.pi + np.linspace(-0.5, 0.5, k) * (k > 1)
  extra = np.stack([r * np.cos(a), r * np.sin(a), a + np.pi / 2], -1)
  both = concat(ctrl, initial_controller(k))
  anchor = both.anchor.copy()
  anchor[:n][anchor[:n] == n] = n + k
  return np.concatenate([pose, extra]), dataclasses.replace(both, anchor=anchor)


def main() -> None:
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--members", type=int, default=2)
  ap.add_argument("--apart", type=float, nargs="+", default=[60.0, 90.0])
  ap.add_argument("--strategies", nargs="+", default=["aligning", "static"])
  ap.add_argument("--seconds", type=float, default=200.0)
  ap.add_argument("--seeds", type=int, default=2)
  ap.add_argument("--explorers", type=int, default=0, help="forward explorers added")
  ap.add_argument("--p", type=float, nargs=2, default=[1e-9, 1e-9],
                  metavar=("P_EXPL_CHAIN", "P_CHAIN_EXPL"))
  ap.add_argument("--model", action="append", default=[], metavar="NAME=VALUE",
                  help="a Model reading, e.g. align_next=beyond")
  args = ap.parse_args()
  params = sj.Params()
  model = sj.Model(**dict(m.split("=") for m in args.model))
  steps = int(round(args.seconds / params.t_control))
  m = args.members
  print("strategy apart_deg seed merges heads_end apart_end_deg apart_min_deg lit_end")
  for apart in args.apart:
    pose, ctrl = with_explorers(*two_chains(m, apart, params), args.explorers, params)
    for strategy in args.strategies:
      for seed in range(args.seeds):
        outcome, trace = sj.run_scenario(sj.Setup(len(pose), strategy), pose, ctrl, steps,
                                         seed=seed, p_expl_chain=args.p[0],
                                         p_chain_expl=args.p[1], params=params, model=model)
        head = np.arctan2(trace.pose[:, [0, m], 1], trace.pose[:, [0, m], 0])
        gap = np.degrees(np.abs(np.angle(np.exp(1j * (head[:, 0] - head[:, 1])))))
        print(strategy, apart, seed, int(outcome.transitions[Cond.MERGE]), int(outcome.n_chains),
              round(float(gap[-1])), round(float(gap.min())), int(outcome.n_lit), flush=True)


if __name__ == "__main__":
  main()
