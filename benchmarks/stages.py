"""Cost of each stage of one control step, timed apart on a batch of trials.

    python -m benchmarks.stages --robots 10 --batch 1024

Stages: camera (noise-free rays for every robot), control (noise, proximity, transition,
behaviour, wheel map), physics (the MJX substeps of one control step), camera + connectivity
(the per-step tally of the diagnostics) and the whole step as the rollout runs it
(``trial.step``, diagnostics included). Each is jitted on its own over the batch and timed
after warm-up. Next to each time: XLA's own estimate of the floating-point operations and
bytes the compiled stage moves per trial, the rates they imply, and the time the bytes alone
would take at the card's peak memory bandwidth (the floor for a memory-bound stage). One MJX
substep is also compiled on its own, since XLA counts the body of a loop (the substep scan)
only once.
"""

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

import swarmjax as sj
from swarmjax.sim import metrics, mjx_stages, trial, world
from swarmjax.sim.controller import initial_controller
from swarmjax.sim.knobs import as_jax, knobs
from swarmjax.sim.model import Model
from swarmjax.sim.physics import MASS_MATRICES, TRANSMISSIONS
from swarmjax.sim.trial import World, control, make_scene, observe, place_robots


def compiled_cost(fn, *args):
  """(compiled function, XLA's flops and bytes-accessed estimates for one call)."""
  compiled = fn.lower(*args).compile()
  cost = compiled.cost_analysis()
  cost = cost[0] if isinstance(cost, (list, tuple)) else cost  # older jax: one per module
  return compiled, float(cost.get("flops", 0.0)), float(cost.get("bytes accessed", 0.0))


def timed(fn, *args, repeats=5):
  jax.block_until_ready(fn(*args))
  times = []
  for _ in range(repeats):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    times.append(time.perf_counter() - t0)
  return float(np.median(times))


def batch_start(setup, params, physics, batch):
  """A batch at its first step: (World, MJX model, keys (B,), pose (B, n, 3), Controller (B, n),
  the rollout's Carry (B,), Knobs at P e->c 0.01, P c->e 0.001)."""
  w = World(setup, params, physics)
  _, mjx_model = world.build_model(setup, params, physics)
  keys = jax.random.split(jax.random.key(0), batch)
  pose = jax.vmap(lambda k: place_robots(k, w)[0])(keys)
  ctrl = jax.vmap(lambda _: initial_controller(setup.n_robots))(jnp.arange(batch))
  carry = jax.vmap(lambda p, c: trial.initial_carry(mjx_model, p, c))(pose, ctrl)
  k = as_jax(knobs(setup.strategy, Model(), np.full(batch, 0.01), np.full(batch, 0.001)))
  return w, mjx_model, keys, pose, ctrl, carry, k


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__)
  parser.add_argument("--robots", type=int, default=10)
  parser.add_argument("--batch", type=int, default=256)
  parser.add_argument("--prey-cm", type=float, default=270.0, help="<= 0: no prey")
  parser.add_argument("--substeps", type=int, default=sj.Physics().substeps)
  parser.add_argument("--solver", default=sj.Physics().solver, choices=("Newton", "CG"))
  parser.add_argument("--iterations", type=int, default=sj.Physics().solver_iterations)
  parser.add_argument("--ls-iterations", type=int, default=sj.Physics().ls_iterations)
  parser.add_argument("--mass-matrix", default=sj.Physics().mass_matrix,
                      choices=MASS_MATRICES, help="Physics.mass_matrix")
  parser.add_argument("--transmission", default=sj.Physics().transmission,
                      choices=TRANSMISSIONS, help="Physics.transmission")
  parser.add_argument("--peak-gbs", type=float, default=3350.0,
                      help="card's memory bandwidth in GB/s for the floor estimate (H100 SXM: "
                           "3350, H200: 4800)")
  parser.add_argument("--r-init", type=float, default=sj.Params().r_init,
                      help="placement radius (larger swarms need more room)")
  args = parser.parse_args(argv)
  params = sj.Params(r_init=args.r_init)
  physics = sj.Physics(timestep=params.t_control / args.substeps, substeps=args.substeps,
                       solver=args.solver, solver_iterations=args.iterations,
                       ls_iterations=args.ls_iterations, mass_matrix=args.mass_matrix,
                       transmission=args.transmission)
  prey = None if args.prey_cm <= 0 else params.prey_distance_for_label(args.prey_cm)
  setup = sj.Setup(args.robots, "moving", prey)
  w, mjx_model, keys, pose, ctrl, carry, k = batch_start(setup, params, physics, args.batch)
  data = carry.data

  def cam(pose, ctrl):
    return observe(pose, make_scene(pose, ctrl, w), w)

  def ctl(pose, ctrl, key, k):
    scene = make_scene(pose, ctrl, w)
    truth = observe(pose, scene, w)
    return control(ctrl, pose, truth, scene, key, k, 0, w)

  def phys(m, data, wheels):
    return world.physics_step(m, data, wheels, params, physics)

  def links(pose, ctrl):
    return metrics.connected_members(ctrl, observe(pose, make_scene(pose, ctrl, w), w))

  def whole(m, carry, key, k):  # the rollout's own step, diagnostics included
    return trial.step(carry, jnp.asarray(0, jnp.int32), m, key, k, w, False)[0]

  wheels = jnp.ones((args.batch, args.robots, 2)) * 0.5
  stages = {
      "camera only": (jax.vmap(cam), (pose, ctrl)),
      "camera + control": (jax.vmap(ctl), (pose, ctrl, keys, k)),
      "one MJX substep": (jax.vmap(mjx_stages.substep_function(physics), in_axes=(None, 0)),
                          (mjx_model.model, data)),
      f"physics ({physics.substeps} substeps)": (jax.vmap(phys, in_axes=(None, 0, 0)),
                                                (mjx_model, data, wheels)),
      "camera + connectivity": (jax.vmap(links), (pose, ctrl)),
      "whole step": (jax.vmap(whole, in_axes=(None, 0, 0, 0)), (mjx_model, carry, keys, k)),
  }
  device = jax.devices()[0].device_kind
  print(f"{device}: {args.robots} robots, batch {args.batch}, {physics.substeps} substeps, "
        f"{physics.solver} {physics.solver_iterations}/{physics.ls_iterations} iterations, "
        f"mass matrix {physics.mass_matrix}; "
        "per trial (XLA cost estimates count a loop body once):")
  print(f"  {'stage':24s} {'time':>10s} {'GFLOP/s':>9s} {'MFLOP':>8s} {'KB moved':>9s} "
        f"{'GB/s':>7s} {'floor':>9s}")
  for name, (fn, args_) in stages.items():
    compiled, flops, nbytes = compiled_cost(jax.jit(fn), *args_)
    t = timed(compiled, *args_) / args.batch
    floor = nbytes / args.batch / (args.peak_gbs * 1e9)
    print(f"  {name:24s} {t * 1e6:8.3f}us {flops / args.batch / t / 1e9:9.1f} "
          f"{flops / args.batch / 1e6:8.3f} {nbytes / args.batch / 1e3:9.1f} "
          f"{nbytes / args.batch / t / 1e9:7.0f} {floor * 1e6:7.3f}us")
    if name == "whole step":
      print(f"  -> {1 / (t * 10_000):.2f} trials/s at 10,000 steps (batch {args.batch})")

if __name__ == "__main__":
  main()
