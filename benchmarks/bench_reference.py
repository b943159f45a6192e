"""Trials per second of the NumPy + MuJoCo C reference, one trial per process on all CPU cores.

    JAX_PLATFORMS=cpu python -m benchmarks.bench_reference --robots 10 --steps 1000

Writes a JSON to --out (default
results/tmp/bench/, ignored by git) and prints one line. Robot-control-steps per
second compare directly with ``bench.py``'s figure for the same setup.
"""

import argparse
import datetime
import json
import os
import platform
import time

import mujoco

import swarmjax as sj
from benchmarks.bench import prey_distance_m
from swarmjax.reference import run_reference_batch
from swarmjax.reference.numpy_sim import reference_physics
from swarmjax.runs.storage import git_commit


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  parser.add_argument("--robots", type=int, default=10)
  parser.add_argument("--strategy", default="moving", choices=sj.STRATEGIES)
  parser.add_argument("--prey-cm", type=float, default=270.0, help="<= 0: no prey")
  parser.add_argument("--steps", type=int, default=1000)
  parser.add_argument("--trials", type=int, default=os.cpu_count())
  parser.add_argument("--processes", type=int, default=os.cpu_count())
  parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "results",
                                                    "tmp", "bench"),
                      help="folder for the JSON (default: %(default)s, ignored by git; a "
                      "record worth keeping is copied to results/bench/)")
  args = parser.parse_args(argv)
  params, physics = sj.Params(), sj.Physics()
  label = None if args.prey_cm <= 0 else int(args.prey_cm)
  setup = sj.Setup(args.robots, args.strategy, prey_distance_m(label, params))
  t0 = time.perf_counter()
  results = run_reference_batch(setup, None, list(range(args.trials)), 0.01, 0.001, args.steps,
                                params, physics, processes=args.processes)
  seconds = time.perf_counter() - t0
  solver = reference_physics(physics)  # what the reference's MuJoCo C ran
  result = {
      "implementation": "numpy+mujoco-c reference", "host": platform.node(),
      "cpu_count": os.cpu_count(), "processes": args.processes, "mujoco": mujoco.__version__,
      "git_commit": git_commit(),
      "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
      "setup": {"n_robots": setup.n_robots, "strategy": setup.strategy,
                "prey_distance_m": setup.prey_distance}, "prey_label_cm": label,
      "solver_iterations": solver.solver_iterations, "ls_iterations": solver.ls_iterations,
      "trials": args.trials, "steps": args.steps, "run_s": seconds,
      "trials_per_s": args.trials / seconds,
      "trials_per_s_at_10000_steps": args.trials / seconds * args.steps / 10_000,
      "robot_steps_per_s": args.trials * args.steps * setup.n_robots / seconds,
      "max_penetration_m": max(r[2] for r in results),
      "mean_trial_step_loop_s": sum(r[3] for r in results) / len(results),
  }
  os.makedirs(args.out, exist_ok=True)
  stamp = datetime.datetime.now().strftime("%Y%m%dT%H%M%S")
  with open(os.path.join(args.out, f"{stamp}-reference-n{setup.n_robots}-s{args.steps}.json"),
            "w") as f:
    json.dump(result, f, indent=1)
  print(f"reference: {args.trials} trials x {args.steps} steps on {args.processes} processes in "
        f"{seconds:.1f} s: {result['robot_steps_per_s']:.3e} robot-steps/s, "
        f"{result['trials_per_s_at_10000_steps']:.4f} trials/s at 10,000 steps")


if __name__ == "__main__":
  main()
