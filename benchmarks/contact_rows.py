"""How many bodies touch at once: the fact that bounds ``Physics.max_contacts``.

    python benchmarks/contact_rows.py --robots 10 --seeds 16 --steps 2000

Runs goal-search trials (moving, prey at the 270 cm label, the grid's corner cells and a middle
one) with every candidate contact, and counts at each control step the pairs (robot-robot,
robot-nest, robot-prey) closer than ``--within`` metres. Prints the largest count and how often
each count occurs: a ``max_contacts`` above the largest leaves the physics unchanged.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np  # noqa: E402

import swarmjax as sj  # noqa: E402
from swarmjax import world  # noqa: E402
from swarmjax.batch import run_batch  # noqa: E402

CELLS = ((0.001, 0.001), (1.0, 1.0), (1.0, 0.001), (0.01, 0.01))


def pair_gaps(pose, params, prey_xy):
  """Gaps (..., pairs) of every candidate pair from poses (..., n, 3), and each pair's two
  bodies (pairs, 2) with the nest as n and the prey as n + 1 (robot-robot pairs first)."""
  xy = pose[..., :2]
  n = xy.shape[-2]
  a, b = np.triu_indices(n, 1)
  gaps = [np.linalg.norm(xy[..., a, :] - xy[..., b, :], axis=-1) - 2 * params.r_sbot,
          np.linalg.norm(xy, axis=-1) - params.r_nest - params.r_sbot]
  bodies = [np.stack([a, b], -1), np.stack([np.arange(n), np.full(n, n)], -1)]
  if not np.isnan(prey_xy).any():
    gaps.append(np.linalg.norm(xy - prey_xy, axis=-1) - params.r_prey - params.r_sbot)
    bodies.append(np.stack([np.arange(n), np.full(n, n + 1)], -1))
  return np.concatenate(gaps, -1), np.concatenate(bodies)


def touching(pose, params, prey_xy, within):
  """Touching pairs per step from poses (..., n, 3)."""
  return (pair_gaps(pose, params, prey_xy)[0] < within).sum(-1)


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  parser.add_argument("--robots", type=int, default=10)
  parser.add_argument("--seeds", type=int, default=16)
  parser.add_argument("--steps", type=int, default=2000)
  parser.add_argument("--within", type=float, default=0.002, help="m: a pair this close counts")
  args = parser.parse_args(argv)
  params = sj.Params()
  setup = sj.Setup(args.robots, "moving", params.prey_distance_for_label(270))
  prey_xy = world.prey_position(setup, params)
  counts = []
  for p_ec, p_ce in CELLS:
    _, trace = run_batch(setup, np.arange(args.seeds), p_ec, p_ce, args.steps, record=True)
    counts.append(touching(trace.pose, params, prey_xy, args.within))  # (B, T)
  counts = np.concatenate([c.ravel() for c in counts])
  values, freq = np.unique(counts, return_counts=True)
  print(f"{args.robots} robots, {len(CELLS)} cells x {args.seeds} seeds x {args.steps} steps: "
        f"at most {counts.max()} pairs within {args.within * 1e3:g} mm at once "
        f"(of {args.robots * (args.robots - 1) // 2 + 2 * args.robots} candidates)")
  for v, f in zip(values, freq):
    print(f"  {v:3d} pairs: {f / counts.size:9.5%} of trial-steps")


if __name__ == "__main__":
  main()
