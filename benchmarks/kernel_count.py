"""Kernels launched per control step, read from the compiled program (no profiler needed).

    python -m benchmarks.kernel_count --robots 10 --batch 8192

Compiles the rollout's own step (``trial.step``, vmapped over a batch) and one substep,
then walks XLA's optimised HLO: every top-level instruction of a computation that is not
bookkeeping (parameter, constant, tuple, get-tuple-element, bitcast) is one kernel launch on
the GPU (a fusion, a library call, a copy, a sort); a while loop counts its body and condition
once per iteration, using the trip count XLA recorded (1 when it recorded none, flagged);
a conditional counts its largest branch. Prints the count per stage and the opcodes that make
it up, and ``--physics NAME=VALUE`` compares a lever.
"""

import argparse
import collections
import json
import os
import re

import jax
import jax.numpy as jnp

import swarmjax as sj
from benchmarks.stages import batch_start
from swarmjax.cli import physics_overrides
from swarmjax.sim import mjx_stages, trial

NOT_KERNELS = {"parameter", "constant", "tuple", "get-tuple-element", "bitcast", "after-all",
               "partition-id", "replica-id", "opt-barrier", "add-dependency", "domain"}


def opcode(line: str):
  """The opcode of one HLO instruction line (``%x = TYPE opcode(...)``), or None."""
  head, sep, rest = line.partition(" = ")
  if not sep or not re.match(r"^\s*(ROOT\s+)?%?[\w.\-]+$", head):
    return None
  rest = rest.lstrip()
  if rest.startswith("("):  # a tuple type: skip to its closing parenthesis
    depth = 0
    for i, ch in enumerate(rest):
      depth += (ch == "(") - (ch == ")")
      if depth == 0:
        rest = rest[i + 1:]
        break
  else:
    rest = rest.split(" ", 1)[1] if " " in rest else ""
  m = re.match(r"\s*([\w\-]+)\(", rest)
  return m.group(1) if m else None


def computations(hlo: str) -> dict:
  """name -> list of instruction lines, for each computation of an HLO module's text."""
  comps, name = {}, None
  for line in hlo.splitlines():
    head = re.match(r"^(?:ENTRY\s+)?%?([\w.\-]+)\s.*\{\s*$", line)
    if head and not line.startswith(" "):
      name = ("ENTRY:" if line.startswith("ENTRY") else "") + head.group(1)
      comps[name] = []
    elif line.startswith("}"):
      name = None
    elif name is not None:
      comps[name].append(line)
  return comps


def count(comps: dict, name: str, unknown: list) -> collections.Counter:
  """Kernel launches of computation ``name`` by opcode (loops expanded)."""
  total = collections.Counter()
  for line in comps[name]:
    op = opcode(line)
    if op is None or op in NOT_KERNELS:
      continue
    if op == "while":
      body = re.search(r"body=%?([\w.\-]+)", line).group(1)
      cond = re.search(r"condition=%?([\w.\-]+)", line).group(1)
      trips = re.search(r'"known_trip_count":\{"n":"(\d+)"', line)
      if trips is None:
        unknown.append(body)
      n = int(trips.group(1)) if trips else 1
      for op_, k in (count(comps, body, unknown) + count(comps, cond, unknown)).items():
        total[op_] += n * k
    elif op == "conditional":
      branches = re.search(r"branch_computations=\{([^}]*)\}", line)
      names = ([b.strip().lstrip("%") for b in branches.group(1).split(",")] if branches else
               [re.search(r"true_computation=%?([\w.\-]+)", line).group(1),
                re.search(r"false_computation=%?([\w.\-]+)", line).group(1)])
      total += max((count(comps, b, unknown) for b in names), key=lambda c: sum(c.values()))
    elif op == "call":
      total += count(comps, re.search(r"to_apply=%?([\w.\-]+)", line).group(1), unknown)
    else:
      total[op] += 1
  return total


def kernels(fn, *args) -> tuple:
  """(Counter of launches by opcode, loop bodies without a known trip count)."""
  hlo = jax.jit(fn).lower(*args).compile().as_text()
  comps = computations(hlo)
  entry = next(n for n in comps if n.startswith("ENTRY:"))
  unknown = []
  return count(comps, entry, unknown), unknown


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  parser.add_argument("--robots", type=int, default=10)
  parser.add_argument("--batch", type=int, default=1024)
  parser.add_argument("--physics", action="append", default=[], metavar="NAME=VALUE",
                      help="a Physics lever to count beside the defaults (repeatable)")
  parser.add_argument("--out", default=None, help="write the counts as JSON here")
  args = parser.parse_args(argv)
  params = sj.Params()
  setup = sj.Setup(args.robots, "moving", params.prey_distance_for_label(270))
  variants = {"defaults": sj.Physics()}
  if args.physics:
    variants[" ".join(args.physics)] = physics_overrides(args.physics, params)
  report = {"device": jax.devices()[0].device_kind, "batch": args.batch, "robots": args.robots}
  for label, physics in variants.items():
    w, mjx_model, keys, _, _, carry, k = batch_start(setup, params, physics, args.batch)
    step = jax.vmap(lambda c, key, kn: trial.step(c, jnp.int32(0), mjx_model, key, kn, w,
                                                  False)[0])
    substep = jax.vmap(lambda d, f=mjx_stages.substep_function(physics): f(mjx_model.model, d))
    for stage, fn, fargs in (("control step", step, (carry, keys, k)),
                             ("one substep", substep, (carry.data,))):
      ops, unknown = kernels(fn, *fargs)
      top = ", ".join(f"{op} {n}" for op, n in ops.most_common(6))
      flag = f"; {len(unknown)} loop(s) without a known trip count, counted once" if unknown else ""
      print(f"{label:28s} {stage:16s} {sum(ops.values()):6d} kernels ({top}){flag}", flush=True)
      report[f"{label} / {stage}"] = {"kernels": sum(ops.values()), "by_opcode": dict(ops),
                                      "loops_without_trip_count": len(unknown)}
  if args.out:
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
      json.dump(report, f, indent=1)


if __name__ == "__main__":
  main()
