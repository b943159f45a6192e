"""What ``swarmjax calibrate`` does with its parsed options: build the variants, run (or resume)
the calibration and its goal-search cells, and write the score."""

import json
import os
import re

import jax

from swarmjax import calibration as cal
from swarmjax.cli.values import parse_overrides, physics_overrides
from swarmjax.runs.storage import require_writable_folder
from swarmjax.sim.model import CHOICES, Model
from swarmjax.sim.params import Params


def goal_check(config, out: str, n_seeds: int, chunk=None, batch=None) -> None:
  """Runs (or resumes) the goal-search check of a calibration config and prints goal.md."""
  goal = cal.run_goal_cells(config, out, tuple(range(n_seeds)), chunk=chunk, batch=batch)
  print(cal.write_goal_outputs(out, goal, config.steps * config.params.t_control))


def calibrate(args):
  changes = []  # one variant per --vary, in the order given: an option may come twice
  for spec in args.vary or ():
    pairs = []
    for pair in re.split(r"\+(?=[A-Za-z_]\w*=)", spec):
      fields = Model if pair.partition("=")[0] in CHOICES else Params
      pairs += parse_overrides([pair], fields, "vary").items()
    changes.append(tuple(pairs))
  if args.vary_only and not changes:
    raise ValueError("--vary-only needs at least one --vary")
  variants = cal.VARIANT_SETS[args.variants]()
  variants = ([] if args.vary_only else variants) + cal.varied(variants[0], changes)
  physics = physics_overrides(args.physics, Params())
  if args.b1_seeds < 2:
    raise ValueError("--b1-seeds must be >= 2")
  if args.from_sweep:
    others = [flag for flag, given in (("--vary", args.vary), ("--physics", args.physics),
                                       ("--score-only", args.score_only),
                                       ("--goal-only", args.goal_only)) if given]
    if others:
      raise ValueError(f"--from-sweep scores the sweep as it ran: drop {', '.join(others)}")
    out = args.out or os.path.join("results", "tmp", "calibration",
                                   os.path.basename(os.path.normpath(args.from_sweep)))
    require_writable_folder(out, "--out")
    scores = cal.score_sweep(args.from_sweep, out, args.measure, args.b1_seeds)
    print(f"{int(scores.holds.sum())} of {len(scores)} claims hold "
          f"({' '.join(scores.claim[scores.holds])}); score.md, score.csv, cells.csv, score.png "
          f"in {out}")
    return scores
  out = args.out or os.path.join("results", "tmp", "calibration", args.variants)
  require_writable_folder(out, "--out")
  if args.score_only:
    trials = cal.read_calibration_chunks(out)
    done = trials[trials["complete"]]
    if done.empty:
      raise ValueError(f"no variant in {out!r} has chunks for every robot count yet")
    meta = {"seeds": done["seed"].nunique(), "steps": json.load(open(
        os.path.join(out, "calibration.json")))["config"]["steps"],
            "grid": done["p_expl_chain"].nunique(),
            "commit": ", ".join(sorted(set(done["commit"]))),
            "device": ", ".join(sorted(set(done["device"])))}
    left = sorted(set(trials["variant"]) - set(done["variant"]))
    measured = cal.recorded_scenes(out, set(done["variant"]), args.b1_seeds)
    scores = cal.write_outputs(out, cal.cell_table(done), args.measure, measured, meta)
    goal = cal.read_goal_chunks(out)
    if goal is not None:
      config = cal.recorded_config(out)
      cal.write_goal_outputs(out, goal, config.steps * config.params.t_control)
    print(f"scored {done['variant'].nunique()} variants from chunks"
          + (f"; not scored (a robot count missing): {', '.join(left)}" if left else ""))
    return scores
  config = cal.CalibrationConfig(variants=tuple(variants),
                                 robots=args.robots, grid=args.grid, seeds=args.seeds,
                                 steps=args.steps, physics=physics)
  if args.goal_seeds < 0:
    raise ValueError("--goal-seeds must be >= 0")
  if args.goal_only:
    if not args.goal_seeds:
      raise ValueError("--goal-only needs --goal-seeds N (N >= 1)")
    return goal_check(config, out, args.goal_seeds, args.chunk, args.batch)
  trials = cal.run_calibration(config, out, chunk=args.chunk, batch=args.batch)
  measured = {}
  for params, variants in config.groups().items():
    found = cal.scenes(params, config.physics, args.b1_seeds)
    measured.update({v.name: found for v in variants})
  meta = {"seeds": len(config.seeds), "steps": config.steps, "grid": len(config.grid),
          "commit": trials["commit"].iloc[0],
          "device": f"{jax.device_count()} x {jax.devices()[0].device_kind}"}
  scores = cal.write_outputs(out, cal.cell_table(trials), args.measure, measured, meta)
  if args.goal_seeds:
    goal_check(config, out, args.goal_seeds, args.chunk, args.batch)
  for name, sub in scores.groupby("variant", sort=False):
    print(f"{name}: {int(sub.holds.sum())} of {len(sub)} claims hold "
          f"({' '.join(sub.claim[sub.holds])}); B1 {measured[name]['B1'][0]:.1f} s per circle, "
          f"B2 {measured[name]['B2'][0]:.2f} circles in 300 s")
  print(f"score.md, score.csv, cells.csv, score.png in {out}")


