"""Trials per second of swarmjax batches: compile time apart from steady-state run time.

    python -m benchmarks.bench --robots 10 --strategy moving --prey-cm 270 --steps 10000 \
        --batch 1024 4096

Writes one JSON per (setup, batch) to --out (default
results/tmp/bench/, ignored by git) and prints a table.
"""

import argparse
import datetime
import json
import os
import platform
import time

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

import swarmjax as sj
from swarmjax.runs.storage import git_commit
from swarmjax.sim.knobs import as_jax, knobs
from swarmjax.sim.model import STRATEGIES, Model
from swarmjax.sim.params import GRID_PROBABILITIES
from swarmjax.sim.physics import (
  CAMERA_THREADS,
  CAMERAS,
  CONSTRAINTS,
  MASS_MATRICES,
  MJX_IMPLS,
  TRANSMISSIONS,
)


def prey_distance_m(label_cm, params):
  """None for no prey, else the label's distance (``Params.prey_distance_for_label``)."""
  return None if label_cm is None else params.prey_distance_for_label(label_cm)


def bench_cells(seeds):
  """(P_expl->chain, P_chain->expl) of the bench's trials: trial i at grid cell i mod 100."""
  grid = np.array(GRID_PROBABILITIES, np.float32)
  return np.repeat(grid, 10)[seeds % 100], np.tile(grid, 10)[seeds % 100]


def bench_batch(setup, batch, steps, params, physics):
  """(jitted rollout, its arguments (MJX model, seeds (batch,), Knobs)) of one bench batch:
  seeds 0 .. batch - 1 at ``bench_cells``."""
  mjx_model, fn = sj.compiled_batch(setup, params, physics, steps)
  seeds = jnp.arange(batch, dtype=jnp.int32)
  k = as_jax(knobs(setup.strategy, Model(), *bench_cells(np.arange(batch))))
  return fn, (mjx_model, seeds, k)


def bench_one(setup, batch, steps, params, physics, repeats):
  """Compiles once, then times ``repeats`` runs of one batch; returns a result dict."""
  fn, args = bench_batch(setup, batch, steps, params, physics)
  t0 = time.perf_counter()
  compiled = fn.lower(*args).compile()
  compile_s = time.perf_counter() - t0
  times = []
  for _ in range(repeats):
    t0 = time.perf_counter()
    outcome, _ = compiled(*args)
    jax.block_until_ready(outcome)
    times.append(time.perf_counter() - t0)
  run_s = float(np.median(times))
  return {
      "device": str(jax.devices()[0].device_kind), "platform": jax.default_backend(),
      "n_devices": 1, "jax": jax.__version__, "mujoco": mujoco.__version__,
      "swarmjax": sj.__version__, "git_commit": git_commit(), "host": platform.node(),
      "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
      "setup": {"n_robots": setup.n_robots, "strategy": setup.strategy,
                "prey_distance_m": setup.prey_distance, "n_obstacles": setup.n_obstacles,
                "arena": params.arena, "arena_size_m": params.arena_size},
      "physics": {"timestep": physics.timestep, "substeps": physics.substeps,
                  "integrator": physics.integrator, "solver": physics.solver,
                  "solver_iterations": physics.solver_iterations,
                  "ls_iterations": physics.ls_iterations,
                  "max_contacts": physics.max_contacts, "impl": physics.impl,
                  "contact_margin": physics.contact_margin,
                  "mass_matrix": physics.mass_matrix, "transmission": physics.transmission,
                  "constraint": physics.constraint, "camera": physics.camera,
                  "camera_run": physics.resolved_camera(jax.default_backend())},
      "batch": batch, "steps": steps, "repeats": repeats, "run_s": run_s, "run_s_all": times,
      "compile_s": compile_s, "trials_per_s": batch / run_s,
      "robot_steps_per_s": batch * steps * setup.n_robots / run_s,
      "nan_trials": int(np.asarray(outcome.nan).sum()),
      "max_penetration_m": float(np.asarray(outcome.max_penetration).max()),
  }


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  parser.add_argument("--robots", type=int, nargs="+", default=[10])
  parser.add_argument("--strategy", default="moving", choices=STRATEGIES)
  parser.add_argument("--prey-cm", type=float, default=270.0,
                      help="prey label (180..405) or nest-edge to prey-edge cm; <=0: no prey")
  parser.add_argument("--steps", type=int, default=10_000)
  parser.add_argument("--batch", type=int, nargs="+", default=[1024])
  parser.add_argument("--repeats", type=int, default=1)
  parser.add_argument("--substeps", type=int, default=sj.Physics().substeps)
  parser.add_argument("--iterations", type=int, default=sj.Physics().solver_iterations)
  parser.add_argument("--ls-iterations", type=int, default=sj.Physics().ls_iterations)
  parser.add_argument("--max-contacts", type=int, default=sj.Physics().max_contacts,
                      help="contact rows per substep (Physics.max_contacts; 0: every candidate)")
  parser.add_argument("--contact-margin", type=float, default=sj.Physics().contact_margin,
                      help="m; contacts act from this gap on (Physics.contact_margin)")
  parser.add_argument("--impl", default=sj.Physics().impl, choices=MJX_IMPLS,
                      help="MJX implementation (Physics.impl; warp needs warp-lang)")
  parser.add_argument("--mass-matrix", default=sj.Physics().mass_matrix,
                      choices=MASS_MATRICES, help="Physics.mass_matrix")
  parser.add_argument("--transmission", default=sj.Physics().transmission,
                      choices=TRANSMISSIONS, help="Physics.transmission")
  parser.add_argument("--constraint", default=sj.Physics().constraint,
                      choices=CONSTRAINTS, help="Physics.constraint (contact rows)")
  parser.add_argument("--camera", default=sj.Physics().camera, choices=CAMERAS,
                      help="Physics.camera (XLA's two passes, the fused Pallas kernel, or auto: "
                           "fused on a GPU)")
  parser.add_argument("--camera-threads", type=int, default=sj.Physics().camera_threads,
                      choices=CAMERA_THREADS, help="Physics.camera_threads (the fused "
                      "camera's threads a program)")
  parser.add_argument("--r-init", type=float, default=sj.Params().r_init,
                      help="placement radius (larger swarms need more room)")
  parser.add_argument("--obstacles", type=int, nargs="+", default=[0],
                      help="static obstacles a trial draws (Setup.n_obstacles; 0: the empty "
                      "plane), one bench per count")
  parser.add_argument("--arena", default=sj.Params().arena,
                      help="walls round the field (Params.arena: none, square or circle)")
  parser.add_argument("--arena-size", type=float, default=sj.Params().arena_size,
                      help="m from the nest's centre to the walls: half the square's side, the "
                      "circle's radius (Params.arena_size)")
  parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "results",
                                                    "tmp", "bench"),
                      help="folder for the JSON (default: %(default)s, ignored by git; a "
                      "record worth keeping is copied to results/bench/)")
  args = parser.parse_args(argv)
  params = sj.Params(r_init=args.r_init, arena=args.arena, arena_size=args.arena_size)
  physics = sj.Physics(timestep=params.t_control / args.substeps, substeps=args.substeps,
                       solver_iterations=args.iterations, ls_iterations=args.ls_iterations,
                       max_contacts=args.max_contacts, impl=args.impl,
                       contact_margin=args.contact_margin, mass_matrix=args.mass_matrix,
                       transmission=args.transmission, constraint=args.constraint,
                       camera=args.camera, camera_threads=args.camera_threads)
  label = None if args.prey_cm <= 0 else (int(args.prey_cm) if args.prey_cm.is_integer()
                                          else args.prey_cm)
  os.makedirs(args.out, exist_ok=True)
  rows = []
  for n, n_obstacles in ((n, k) for n in args.robots for k in args.obstacles):
    setup = sj.Setup(n, args.strategy, prey_distance_m(label, params), n_obstacles)
    for batch in args.batch:
      result = bench_one(setup, batch, args.steps, params, physics, args.repeats)
      result["prey_label_cm"] = label
      stamp = datetime.datetime.now().strftime("%Y%m%dT%H%M%S")
      name = (f"{stamp}-{result['platform']}-n{n}-{args.strategy}"
              + (f"-o{n_obstacles}" if n_obstacles else "")
              + ("" if args.arena == "none" else f"-{args.arena}{args.arena_size:g}m")
              + f"-b{batch}-s{args.steps}"
              f"-sub{args.substeps}-it{args.iterations}"
              + (f"-k{args.max_contacts}" if args.max_contacts else "")
              + (f"-m{args.contact_margin * 1000:g}mm" if args.contact_margin else "")
              + {"recomputed": "", "constant": "-constM", "diagonal": "-diagM"}[args.mass_matrix]
              + ("-planarT" if args.transmission == "planar" else "")
              + ("-planarC" if args.constraint == "planar" else "")
              + ("-fusedCam" if result["physics"]["camera_run"] == "fused" else "")
              + ("" if args.camera_threads == sj.Physics().camera_threads
                 else f"-cam{args.camera_threads}t") + ".json")
      with open(os.path.join(args.out, name), "w") as f:
        json.dump(result, f, indent=1)
      rows.append(result)
      print(f"n={n:3d} obstacles={n_obstacles:3d} batch={batch:6d} steps={args.steps:6d} "
            f"compile={result['compile_s']:7.1f}s "
            f"run={result['run_s']:8.2f}s trials/s={result['trials_per_s']:9.2f} "
            f"robot-steps/s={result['robot_steps_per_s']:.3e} nan={result['nan_trials']}",
            flush=True)
  return rows


if __name__ == "__main__":
  main()
