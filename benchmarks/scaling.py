"""Cost against the group size: robot-control-steps per second and memory per trial of the
default physics at each robot count, in one process on one device, and a figure of both.

    python -m benchmarks.scaling --robots 5 10 20 40 80 --steps 1000 [--batch 4096]

Chain formation, moving strategy, the bench's cells (``bench.bench_cells``); the start disc
follows ``Params.r_init_rule``. Memory per trial is XLA's own count of the compiled batch
(arguments, outputs and temporaries, ``memory_analysis``) divided by the batch; beside it the
device's own peak, where its backend counts it. Writes ``scaling-<device>-<first>to<last>.json``
(naming the commit; rewritten after each size) and ``.png`` to --out (default
results/tmp/bench/); ``--plot JSON`` draws the figure of a JSON written before (on a machine
without matplotlib, say).
"""

import argparse
import datetime
import json
import os
import time

import jax
import jax.numpy as jnp
import numpy as np

import swarmjax as sj
from benchmarks.bench import bench_cells
from swarmjax.runs.chunks import auto_batch
from swarmjax.runs.storage import git_commit
from swarmjax.sim.knobs import as_jax, knobs


def measure(n_robots: int, batch: int, steps: int, params, physics) -> dict:
  """One compiled batch of ``n_robots``: compile and run seconds, rates and bytes per trial."""
  setup = sj.Setup(n_robots, "moving")
  mjx_model, fn = sj.compiled_batch(setup, params, physics, steps)
  seeds = jnp.arange(batch, dtype=jnp.int32)
  k = as_jax(knobs("moving", sj.Model(), *bench_cells(np.arange(batch))))
  t0 = time.perf_counter()
  compiled = fn.lower(mjx_model, seeds, k).compile()
  compile_s = time.perf_counter() - t0
  memory = compiled.memory_analysis()
  used = sum(getattr(memory, f, 0) or 0 for f in ("argument_size_in_bytes",
                                                  "output_size_in_bytes",
                                                  "temp_size_in_bytes"))
  t0 = time.perf_counter()
  outcome, _ = compiled(mjx_model, seeds, k)
  jax.block_until_ready(outcome)
  run_s = time.perf_counter() - t0
  stats = jax.devices()[0].memory_stats() or {}
  return {"n_robots": n_robots, "batch": batch, "steps": steps, "compile_s": compile_s,
          # the device's peak so far (this size or an earlier one), where its backend counts it
          "device_peak_bytes": stats.get("peak_bytes_in_use"),
          "run_s": run_s, "trials_per_s": batch / run_s,
          "robot_steps_per_s": batch * steps * n_robots / run_s,
          "bytes_per_trial": used / batch,
          "nan_trials": int(np.asarray(outcome.nan).sum()),
          "max_penetration_m": float(np.asarray(outcome.max_penetration).max())}


def figure(rows: list, device: str, path: str) -> None:
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  n = [r["n_robots"] for r in rows]
  fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6), layout="constrained")
  a.plot(n, [r["robot_steps_per_s"] for r in rows], "o-")
  a.set(xscale="log", yscale="log", xlabel="robots", ylabel="robot-control-steps / s",
        title="throughput")
  b.plot(n, [r["bytes_per_trial"] / 2**20 for r in rows], "o-", color="tab:orange")
  b.set(xscale="log", yscale="log", xlabel="robots", ylabel="MiB per trial (XLA's count)",
        title="memory")
  for ax in (a, b):
    ax.set_xticks(n, [str(v) for v in n])
    ax.minorticks_off()
  fig.suptitle(f"default physics against the group size, {device}", fontsize=10)
  fig.savefig(path, dpi=110)
  plt.close(fig)


def write(record: dict, path: str) -> None:
  """The JSON, rewritten whole after every size, so a run cut short keeps what it measured."""
  tmp = path + ".tmp"
  with open(tmp, "w") as f:
    json.dump(record, f, indent=1)
  os.replace(tmp, path)


def plot(json_path: str) -> str:
  """Draws a scaling JSON's figure beside it; returns the figure's path."""
  with open(json_path) as f:
    record = json.load(f)
  path = json_path[:-len(".json")] + ".png"
  figure(record["rows"], record["device"], path)
  return path


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  parser.add_argument("--robots", type=int, nargs="+", default=[5, 10, 20, 40, 80])
  parser.add_argument("--steps", type=int, default=1000)
  parser.add_argument("--batch", type=int, default=None,
                      help="trials a batch (default: the sweep's batch for each size)")
  parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "results",
                                                    "tmp", "bench"),
                      help="folder for the JSON and the figure (ignored by git)")
  parser.add_argument("--plot", metavar="JSON", default=None,
                      help="run nothing: draw the figure of a scaling JSON written before")
  args = parser.parse_args(argv)
  if args.plot:
    print(plot(args.plot))
    return
  params, physics = sj.Params(), sj.Physics()
  device = str(jax.devices()[0].device_kind)
  os.makedirs(args.out, exist_ok=True)
  name = f"scaling-{device.replace(' ', '_')}-{args.robots[0]}to{args.robots[-1]}"
  path = os.path.join(args.out, f"{name}.json")
  record = {"device": device, "git_commit": git_commit(), "jax": jax.__version__,
            "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "steps": args.steps, "rows": []}
  rows = record["rows"]
  for n in args.robots:
    batch = args.batch or auto_batch(n, params, physics, 1)
    rows.append(measure(n, batch, args.steps, params, physics))
    r = rows[-1]
    print(f"n={n:4d} batch={batch:6d} compile={r['compile_s']:6.1f}s run={r['run_s']:7.2f}s "
          f"robot-steps/s={r['robot_steps_per_s']:.3e} MiB/trial={r['bytes_per_trial'] / 2**20:.2f}"
          f" nan={r['nan_trials']}", flush=True)
    write(record, path)
  try:
    plot(path)
  except ImportError:  # a machine without matplotlib: draw it later with --plot
    print(f"no figure here: python -m benchmarks.scaling --plot {path}")
  base = next((r for r in rows if r["n_robots"] == 10), rows[0])
  for r in rows:
    print(f"{r['n_robots']} robots: {r['robot_steps_per_s'] / base['robot_steps_per_s']:.2f}x "
          f"the robot-steps/s at {base['n_robots']}")


if __name__ == "__main__":
  main()
