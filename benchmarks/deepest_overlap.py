"""Which pair, at what closing speed and in what crowd, gives a batch's deepest overlaps.

    python benchmarks/deepest_overlap.py --physics substeps=3 --physics contact_margin=0.003 \
        --batch 64 --chunks 4 --steps 3000

Runs the bench's scene (goal search, 10 robots, moving, prey at the 270 cm label, trial i at grid
cell i mod 100 with seed i) with every step recorded. For each trial it finds the control step of
its deepest overlap (``Trace.min_gap``, exact at the substeps) and the pair that made it (the one
closest at the step's start or end poses): robot-robot, robot-nest or robot-prey; the speed at
which that pair closed over the step before; how many other bodies touched the pair's robots
then (a pile-up pushes harder than one robot's drive); and the robots' states. Prints the
deepest trials and a summary per pair kind; writes every trial's row as CSV to --csv.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.dirname(__file__))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import swarmjax as sj  # noqa: E402
from swarmjax import config, world  # noqa: E402
from swarmjax.batch import run_batch  # noqa: E402
from swarmjax.cli import physics_overrides  # noqa: E402
from swarmjax.codes import State  # noqa: E402
from bench import bench_cells  # noqa: E402
from contact_rows import pair_gaps  # noqa: E402


def deepest_events(trace, params, prey_xy, t_control, within):
  """One dict per trial: its deepest overlap's step, pair, closing speed and crowd."""
  n = trace.pose.shape[2]
  rows = []
  for i in range(trace.min_gap.shape[0]):
    t = int(np.argmin(trace.min_gap[i]))
    before, after = max(t - 1, 0), min(t + 1, trace.pose.shape[1] - 1)
    gaps, bodies = pair_gaps(trace.pose[i, [before, t, after]], params, prey_xy)  # (3, pairs)
    pair = int(np.argmin(np.minimum(gaps[1], gaps[2])))
    a, b = bodies[pair]
    robots = [a] if b >= n else [a, b]
    touch = gaps[1] < within
    others = (touch & np.isin(bodies, robots).any(-1)).sum() - touch[pair]
    state = trace.ctrl.state[i, t]
    rows.append({
        "trial": i, "step": t, "overlap_mm": -1e3 * float(trace.min_gap[i, t]),
        "pair_gap_mm": -1e3 * float(min(gaps[1, pair], gaps[2, pair])),
        "pair": "robot-robot" if b < n else ("robot-nest" if b == n else "robot-prey"),
        "closing_m_s": float(gaps[0, pair] - gaps[1, pair]) / t_control,
        "others_touching": int(others),
        "states": "+".join(State(int(state[r])).name.lower() for r in robots),
    })
  return rows


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  parser.add_argument("--physics", action="append", default=[], metavar="NAME=VALUE",
                      help="physics settings (as swarmjax's --physics)")
  parser.add_argument("--robots", type=int, default=10)
  parser.add_argument("--strategy", default="moving", choices=config.STRATEGIES)
  parser.add_argument("--prey-cm", type=float, default=270)
  parser.add_argument("--batch", type=int, default=64, help="trials per compiled batch")
  parser.add_argument("--chunks", type=int, default=1, help="batches (seeds continue)")
  parser.add_argument("--steps", type=int, default=3000)
  parser.add_argument("--within", type=float, default=0.003,
                      help="m: another body this close to the pair's robots counts as touching")
  parser.add_argument("--top", type=int, default=10, help="deepest trials to print")
  parser.add_argument("--csv", default=None, help="write every trial's row here")
  args = parser.parse_args(argv)
  params = sj.Params()
  physics = physics_overrides(args.physics, params)
  setup = sj.Setup(args.robots, args.strategy, params.prey_distance_for_label(args.prey_cm))
  prey_xy = world.prey_position(setup, params)
  rows = []
  for c in range(args.chunks):
    seeds = np.arange(c * args.batch, (c + 1) * args.batch)
    p_ec, p_ce = bench_cells(seeds)
    _, trace = run_batch(setup, seeds, p_ec, p_ce, args.steps, physics=physics, record=True)
    for row in deepest_events(trace, params, prey_xy, params.t_control, args.within):
      rows.append({**row, "trial": int(seeds[row["trial"]]), "p_expl_chain": p_ec[row["trial"]],
                   "p_chain_expl": p_ce[row["trial"]]})
    print(f"chunk {c + 1}/{args.chunks}: deepest so far "
          f"{max(r['overlap_mm'] for r in rows):.2f} mm", flush=True)
  frame = pd.DataFrame(rows)
  if args.csv:
    frame.to_csv(args.csv, index=False)
  print(f"\n{physics}\n{len(frame)} trials x {args.steps} steps; deepest {args.top}:")
  print(frame.nlargest(args.top, "overlap_mm").to_string(index=False, float_format="%.3f"))
  touched = frame[frame.overlap_mm > 0]
  print("\nper pair kind (trials whose deepest overlap it made, of those that touched):")
  print(touched.groupby("pair").agg(
      trials=("overlap_mm", "size"), deepest_mm=("overlap_mm", "max"),
      p99_mm=("overlap_mm", lambda x: np.quantile(x, 0.99)),
      closing_m_s=("closing_m_s", "median"),
      others_touching=("others_touching", "mean")).to_string(float_format="%.3f"))


if __name__ == "__main__":
  main()
