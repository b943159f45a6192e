"""Where a control step's device time goes: the rollout's kernels, timed by JAX's profiler.

    python -m benchmarks.profile_step --batch 8192 --steps 20 --out results/bench/profile.json

Compiles the bench's rollout (10-robot goal search, moving, prey at 270 cm, the bench's cells),
runs it once to warm up, then once under ``jax.profiler.trace``, and reads the trace back
(``jax.profiler.ProfileData``): every device event that names its HLO instruction is one
kernel (on the CPU backend, one thunk). Each instruction is matched to the compiled HLO's
text for its opcode, library target and ``op_name``, whose path of named scopes says which
stage made it. MJX names its own stages (``forward/fwd_position``, ``solve`` ...); this script
adds scopes for the stages inside them and for swarmjax's (``SCOPES``). Scopes are metadata
only: the compiled arithmetic is the same (the rate printed here is that of the scoped program).

Prints kernels and device time per control step, the share of the wall time the device was
busy, the time by stage and the costliest instructions; ``--out`` writes all of it as JSON.
"""

import argparse
import collections
import functools
import glob
import json
import os
import re
import tempfile
import time

import jax
from mujoco.mjx._src import collision_driver, constraint, passive, smooth, solver

import swarmjax as sj
from benchmarks.bench import bench_batch
from benchmarks.kernel_count import computations, opcode
from swarmjax.cli import physics_overrides
from swarmjax.runs.storage import git_commit
from swarmjax.sim import metrics, mjx_stages, trial, world

# (module, function name): functions called through their module's globals at run time, so a
# wrapped copy put back in the module is the one the traced program calls.
SCOPES = (
    (trial, "make_scene"), (trial, "observe"), (trial, "control"), (metrics, "connected_members"),
    (world, "physics_step"), (world, "_min_gap"),
    (smooth, "kinematics"), (smooth, "com_pos"), (smooth, "crb"), (smooth, "factor_m"),
    (smooth, "transmission"), (smooth, "com_vel"), (smooth, "rne"), (smooth, "solve_m"),
    (passive, "passive"), (collision_driver, "collision"), (constraint, "make_constraint"),
    (solver, "_update_constraint"), (solver, "_update_gradient"), (solver, "_linesearch"),
    (mjx_stages, "planar_transmission"), (mjx_stages, "planar_constraint"),
    (mjx_stages, "_diagonal_newton_solve"), (mjx_stages, "_woodbury_gradient"),
    (mjx_stages, "_cholesky_solve"),
)
# MJX's own named scopes (mujoco/mjx/_src/forward.py), and this script's.
STAGE_NAMES = ("step", "forward", "fwd_position", "fwd_velocity", "fwd_actuation",
               "fwd_acceleration", "solve", "euler", "_advance", "_integrate_pos"
               ) + tuple(name for _, name in SCOPES)
CONTAINERS = {"while", "conditional", "call"}


def add_scopes():
  """Wraps every function of ``SCOPES`` in a ``jax.named_scope`` of its own name."""
  wrapped = {}
  for module, name in SCOPES:
    fn = getattr(module, name)

    @functools.wraps(fn)
    def scoped(*args, _fn=fn, _name=name, **kwargs):
      with jax.named_scope(_name):
        return _fn(*args, **kwargs)

    setattr(module, name, scoped)
    wrapped[fn] = scoped
  # The constant and diagonal steps take their transmission and constraint rows from these
  # tables, which hold the functions themselves: put the wrapped ones in their place.
  for table in ("TRANSMISSION_STAGES", "CONSTRAINT_ROW_STAGES"):
    setattr(mjx_stages, table,
            {k: wrapped.get(fn, fn) for k, fn in getattr(mjx_stages, table).items()})


def hlo_instructions(hlo: str) -> dict:
  """(instruction name -> (opcode, custom-call target or "", stage, computation), computation
  -> its two commonest outer stages and their shares of its named instructions) from compiled
  HLO text.

  The stage is the path of known scopes in the instruction's ``op_name`` ("" for an instruction
  that XLA made without one: a dot split off a fusion, a copy). The computation (a loop's body,
  the entry) places every instruction, named or not: the substep loop's body holds the physics."""
  table, comps = {}, collections.defaultdict(collections.Counter)
  for comp, lines in computations(hlo).items():
    comp = comp.removeprefix("ENTRY:")
    for line in lines:
      head = re.match(r"^\s*(?:ROOT\s+)?%?([\w.\-]+) = ", line)
      if not head:
        continue
      target = re.search(r'custom_call_target="([^"]*)"', line)
      op_name = re.search(r'op_name="([^"]*)"', line)
      stage = stage_of(op_name.group(1)) if op_name else ""
      if stage:
        comps[comp][stage.split("/")[0]] += 1
      table[head.group(1)] = (opcode(line) or "?", target.group(1) if target else "", stage, comp)
  return table, {c: ", ".join(f"{stage} {100 * k / sum(n.values()):.0f}%"
                               for stage, k in n.most_common(2)) for c, n in comps.items()}


def stage_of(op_name: str) -> str:
  """The path of known stage scopes in an ``op_name`` ("" when it names none)."""
  return "/".join(part for part in op_name.split("/") if part in STAGE_NAMES)


def device_events(trace_dir: str) -> tuple:
  """(plane name, [(instruction, duration ns, named by the profiler)]) of the trace's kernels:
  a GPU plane's stream lines when there is one, else the host's thunks. A kernel that the
  profiler does not tie to an HLO instruction (one launched inside a CUDA graph, a library's
  own kernel) keeps its kernel name, which for XLA's fusions is the instruction's with "_"
  for "."."""
  path = sorted(glob.glob(os.path.join(trace_dir, "**", "*.xplane.pb"), recursive=True))[-1]
  data = jax.profiler.ProfileData.from_file(path)
  planes = list(data.planes)
  gpu = [p for p in planes if p.name.startswith("/device:GPU")]
  plane = gpu[0] if gpu else next(p for p in planes if p.name == "/host:CPU")
  lines = list(plane.lines)
  streams = [ln for ln in lines if ln.name.startswith("Stream")]
  events = []
  for line in streams or lines:
    for ev in line.events:
      stats = dict(ev.stats)
      if ev.duration_ns > 0 and ("hlo_op" in stats or streams):
        named = "hlo_op" in stats
        events.append((str(stats["hlo_op"]) if named else ev.name, float(ev.duration_ns), named))
  return plane.name, events


def lookup(table: dict, op: str) -> tuple:
  """``table``'s row for an instruction or a kernel named after one ("loop_fusion_3")."""
  if op in table:
    return table[op]
  dotted = re.sub(r"_(\d+)$", r".\1", op)
  return table.get(dotted, ("?", "", "", "?"))


def profile(batch, steps, params, physics, top, n_robots=10):
  """Compiles, warms up, traces one run; returns the report dict."""
  setup = sj.Setup(n_robots, "moving", params.prey_distance_for_label(270))
  fn, args = bench_batch(setup, batch, steps, params, physics)
  compiled = fn.lower(*args).compile()
  table, comp_stage = hlo_instructions(compiled.as_text())
  jax.block_until_ready(compiled(*args))
  with tempfile.TemporaryDirectory() as trace_dir:
    with jax.profiler.trace(trace_dir):
      t0 = time.perf_counter()
      jax.block_until_ready(compiled(*args))
      wall_s = time.perf_counter() - t0
    plane, events = device_events(trace_dir)
  # A loop's or call's thunk on the CPU spans its body's thunks: only the leaves are kernels.
  events = [e for e in events if lookup(table, e[0])[0] not in CONTAINERS]
  by_op = collections.defaultdict(lambda: [0, 0.0])
  for op, ns, _ in events:
    by_op[op][0] += 1
    by_op[op][1] += ns
  by_stage = collections.defaultdict(lambda: [0, 0.0])
  by_comp = collections.defaultdict(lambda: [0, 0.0])
  ops = []
  for op, (n, ns) in by_op.items():
    opcode, target, stage, comp = lookup(table, op)
    stage = stage or "(no stage)"
    comp = f"{comp_stage.get(comp) or 'no stage'} [{comp}]"
    for group, key in ((by_stage, stage), (by_comp, comp)):
      group[key][0] += n
      group[key][1] += ns
    ops.append({"hlo_op": op, "opcode": opcode, "target": target, "stage": stage,
                "computation": comp,
                "launches_per_step": n / steps, "us_per_step": ns / steps / 1e3})
  busy_ns = sum(ns for _, ns, _ in events)
  ops.sort(key=lambda o: -o["us_per_step"])
  return {
      "device": str(jax.devices()[0].device_kind), "platform": jax.default_backend(),
      "jax": jax.__version__, "git_commit": git_commit(), "plane": plane,
      "n_robots": n_robots, "batch": batch, "steps": steps, "substeps": physics.substeps,
      "solver_iterations": physics.solver_iterations, "max_contacts": physics.max_contacts,
      "wall_s": wall_s, "trials_per_s": batch / wall_s,
      "kernels_per_step": len(events) / steps,
      "unnamed_share": sum(ns for _, ns, named in events if not named) / busy_ns,
      "device_us_per_step": busy_ns / steps / 1e3,
      "wall_us_per_step": wall_s / steps * 1e6,
      "busy_share": busy_ns / (wall_s * 1e9),
      **{name: {key: {"launches_per_step": n / steps, "us_per_step": ns / steps / 1e3,
                      "share": ns / busy_ns}
                for key, (n, ns) in sorted(group.items(), key=lambda kv: -kv[1][1])}
         for name, group in (("by_stage", by_stage), ("by_computation", by_comp))},
      "top_ops": ops[:top], "ops": len(ops),
  }


def print_report(r):
  print(f"{r['device']} ({r['plane']}), {r['n_robots']} robots, batch {r['batch']}, "
        f"{r['steps']} steps, "
        f"{r['substeps']} substeps, {r['solver_iterations']} Newton iteration(s), "
        f"max_contacts {r['max_contacts']}")
  print(f"wall {r['wall_us_per_step']:.0f} us per control step ({r['trials_per_s']:.1f} trials/s "
        f"at {r['steps']} steps); kernels {r['kernels_per_step']:.0f} per step, busy "
        f"{r['device_us_per_step']:.0f} us ({100 * r['busy_share']:.0f}% of the wall time); "
        f"per trial-step {r['device_us_per_step'] / r['batch']:.3f} us busy; "
        f"{100 * r['unnamed_share']:.0f}% of it in kernels the profiler did not tie to an "
        f"instruction")
  for group in ("by_computation", "by_stage"):
    print(f"{group[3:]:60s} {'launches':>9s} {'us/step':>9s} {'share':>6s}")
    for key, s in r[group].items():
      print(f"{key[:60]:60s} {s['launches_per_step']:9.1f} {s['us_per_step']:9.1f} "
            f"{100 * s['share']:5.1f}%")
  print(f"{'instruction':28s} {'opcode':14s} {'target':22s} {'launches':>8s} {'us/step':>8s} stage")
  for o in r["top_ops"]:
    print(f"{o['hlo_op'][:28]:28s} {o['opcode'][:14]:14s} {o['target'][:22]:22s} "
          f"{o['launches_per_step']:8.1f} {o['us_per_step']:8.1f} {o['stage'][-50:]}")


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  parser.add_argument("--batch", type=int, default=8192)
  parser.add_argument("--robots", type=int, default=10,
                      help="group size (the start disc follows Params.r_init_rule)")
  parser.add_argument("--steps", type=int, default=20,
                      help="control steps traced (the trace grows with steps x kernels)")
  parser.add_argument("--physics", action="append", default=[], metavar="NAME=VALUE",
                      help="Physics settings other than the defaults (repeatable)")
  parser.add_argument("--top", type=int, default=25, help="instructions listed")
  parser.add_argument("--out", default=None, help="write the report as JSON here")
  args = parser.parse_args(argv)
  params = sj.Params()
  physics = physics_overrides(args.physics, params)
  add_scopes()
  report = profile(args.batch, args.steps, params, physics, args.top, args.robots)
  print_report(report)
  if args.out:
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
      json.dump(report, f, indent=1)
  return report


if __name__ == "__main__":
  main()
