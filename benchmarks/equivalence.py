"""Same outcomes? A physics lever against the default physics, on the same seeds.

    python -m benchmarks.equivalence --physics max_contacts=24 --seeds 500

The rule, fixed before any lever was measured: 10-robot goal search (moving, prey
at the 270 cm label), 10,000 steps, three cells of the goal-search sub-grid, 500 seeds each.
Per cell, the success rate and the mean largest distance of the lever may differ from the
default's by at most 3 standard errors of the difference (the two runs' SEs added in
quadrature); and no trial may show a NaN or an overlap beyond the 5 mm bound. Prints one line
per cell and measure and ``equivalent: yes/no``; writes a JSON beside the bench results.
"""

import argparse
import datetime
import json
import os

import jax
import numpy as np

import swarmjax as sj
from swarmjax.cli import parse_overrides
from swarmjax.runs.storage import git_commit
from swarmjax.sim.batch import run_batch

CELLS = ((0.02, 0.001), (0.1, 0.02), (0.5, 0.2))  # (P e->c, P c->e)


def cell_stats(outcome, cells, seeds):
  """Per cell: (success rate, its SE, mean max distance, its SE)."""
  success = np.asarray(outcome.success, float).reshape(len(cells), seeds)
  dist = np.asarray(outcome.max_distance, float).reshape(len(cells), seeds)
  return [(s.mean(), s.std(ddof=1) / np.sqrt(seeds), d.mean(), d.std(ddof=1) / np.sqrt(seeds))
          for s, d in zip(success, dist)]


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  parser.add_argument("--physics", action="append", required=True, metavar="NAME=VALUE",
                      help="the lever: a Physics field changed (repeatable)")
  parser.add_argument("--seeds", type=int, default=500, help="seeds per cell")
  parser.add_argument("--steps", type=int, default=10_000)
  parser.add_argument("--robots", type=int, default=10)
  parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "results",
                                                    "tmp", "bench"),
                      help="folder for the JSON (default: %(default)s, ignored by git; a "
                      "record worth keeping is copied to results/bench/)")
  args = parser.parse_args(argv)
  params = sj.Params()
  lever = parse_overrides(args.physics, sj.Physics, "physics")
  setup = sj.Setup(args.robots, "moving", params.prey_distance_for_label(270))
  p_ec = np.repeat([c[0] for c in CELLS], args.seeds)
  p_ce = np.repeat([c[1] for c in CELLS], args.seeds)
  seeds = np.tile(np.arange(args.seeds), len(CELLS))
  stats, health = {}, {}
  for name, physics in (("default", sj.Physics()), ("lever", sj.Physics(**lever))):
    out = run_batch(setup, seeds, p_ec, p_ce, args.steps, physics=physics)
    stats[name] = cell_stats(out, CELLS, args.seeds)
    health[name] = (int(np.asarray(out.nan).sum()), float(np.asarray(out.max_penetration).max()))
  ok = all(n == 0 and pen <= sj.MAX_OVERLAP_M for n, pen in health.values())
  rows = []
  for cell, a, b in zip(CELLS, stats["default"], stats["lever"]):
    for what, i in (("success", 0), ("max distance m", 2)):
      diff, se = b[i] - a[i], float(np.hypot(a[i + 1], b[i + 1]))
      within = abs(diff) <= 3 * se
      ok &= within
      rows.append({"cell": cell, "measure": what, "default": a[i], "lever": b[i],
                   "difference": diff, "se": se, "within_3se": bool(within)})
      print(f"P e->c {cell[0]:g}, P c->e {cell[1]:g}: {what:15s} default {a[i]:.3f} lever "
            f"{b[i]:.3f} difference {diff:+.3f} (3 SE {3 * se:.3f}) {'ok' if within else 'NO'}")
  for name, (n, pen) in health.items():
    print(f"{name}: {n} NaN trials, largest overlap {pen * 1e3:.2f} mm")
  print(f"equivalent: {'yes' if ok else 'no'} ({lever})")
  os.makedirs(args.out, exist_ok=True)
  stamp = datetime.datetime.now().strftime("%Y%m%dT%H%M%S")
  name = "-".join(f"{k}{v}" for k, v in lever.items())
  with open(os.path.join(args.out, f"{stamp}-equivalence-{name}.json"), "w") as f:
    json.dump({"device": str(jax.devices()[0].device_kind), "git_commit": git_commit(),
               "lever": lever, "seeds": args.seeds, "steps": args.steps, "rows": rows,
               "health": health, "equivalent": bool(ok)}, f, indent=1, default=float)


if __name__ == "__main__":
  main()
