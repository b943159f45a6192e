"""Cost of one MJX substep of the 10-robot goal-search scene under variants of the MJCF model:
solver iterations, MuJoCo flags, and (as counterfactuals outside docs/model.md, section 3) the model without
actuators or without the heading hinge; and under another substep function: MJX's step without
the stages that recompute the mass matrix, which is constant in this scene. For each: time per
trial-substep, XLA's estimates of the flops and bytes one substep moves per trial, and for
another substep function how far its positions end from ``mjx.step``'s.

    python benchmarks/mjx_variants.py --batch 256 --substeps 50

The variants only rewrite the MJCF that ``swarmjax.world.build_mjcf`` produces, or the substep
function; the controller is not involved (constant drive commands), so this isolates what MJX
itself costs.
"""

import argparse
import functools
import os
import re
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import swarmjax as sj  # noqa: E402
from benchmarks.stages import compiled_cost  # noqa: E402
from swarmjax import world  # noqa: E402
from swarmjax.trial import World, place_robots  # noqa: E402
from swarmjax.world import mujoco, mjx  # noqa: E402


# name: (Physics overrides of the default, the MuJoCo <flag> element's attributes ("": swarmjax's
# own), drop the actuators, drop the hinge, the substep function). "Newton 1/1" names one
# iteration and one line-search step (the default has two iterations since 2026-12-20).
ONE = dict(solver_iterations=1, ls_iterations=1)
MJX_OWN = dict(mass_matrix="recomputed", transmission="mjx", constraint="mjx")
VARIANTS = {
    "Newton 4/4, eulerdamp on": (dict(solver_iterations=4, ls_iterations=4), 'eulerdamp="enable"',
                                 False, False, mjx.step),
    "Newton 4/4": (dict(solver_iterations=4, ls_iterations=4), "", False, False, mjx.step),
    "MJX's own step": (MJX_OWN, "", False, False, mjx.step),
    "Newton 1/1, MJX's own step": (dict(ONE, **MJX_OWN), "", False, False, mjx.step),
    "Newton 1/1, all 65 contacts": (dict(ONE, max_contacts=0, **MJX_OWN), "", False, False,
                                    mjx.step),
    "Newton 1/1, no warmstart": (ONE, 'eulerdamp="disable" warmstart="disable"', False, False,
                                 mjx.step),
    "CG 4/4": (dict(solver="CG", solver_iterations=4, ls_iterations=4, **MJX_OWN), "", False,
               False, mjx.step),
    "no actuators (forces applied)": ({}, "", True, False, mjx.step),
    "no actuators, no hinge (nv = 2n)": ({}, "", True, True, mjx.step),
    "constant mass matrix, MJX's transmission": ({}, "", False, False, world.constant_mass_step),
    "diagonal mass matrix, MJX's transmission": ({}, "", False, False, world.diagonal_mass_step),
    "diagonal, planar transmission (default)": ({}, "", False, False,
                                                world.substep_function(sj.Physics())),
}


def model_xml(setup, params, physics, flags, no_actuators, no_hinge):
  xml = world.build_mjcf(setup, params, physics)
  if flags:
    own = '<flag eulerdamp="disable"/>'
    assert own in xml, "world.build_mjcf's <flag> element changed"
    xml = xml.replace(own, f"<flag {flags}/>")
  if no_actuators:
    xml = re.sub(r"<actuator>.*</actuator>", "", xml, flags=re.S)
  if no_hinge:
    xml = re.sub(r'<joint name="heading\d+" type="hinge" axis="0 0 1"/>', "", xml)
  return xml


def measure(name, setup, params, pose, batch, substeps, overrides, flags, no_act, no_hinge, step):
  physics = sj.Physics(**overrides)
  model = mujoco.MjModel.from_xml_string(model_xml(setup, params, physics, flags, no_act,
                                                   no_hinge))
  m = mjx.put_model(model)
  n = setup.n_robots
  per_robot = 2 if no_hinge else 3
  qpos = pose[:, :, :per_robot].reshape(batch, -1)
  data = jax.vmap(lambda q: mjx.make_data(m).replace(qpos=q))(qpos)
  if no_act:  # the drive's forces as applied generalised forces instead
    force = jnp.array([0.5, 0.2, 0.01][:per_robot] * n, data.qpos.dtype)
    data = data.replace(qfrc_applied=jnp.broadcast_to(force, data.qfrc_applied.shape))
  else:
    ctrl = jnp.array([params.v_max, 0.0, 0.5] * n, data.qpos.dtype)
    data = data.replace(ctrl=jnp.broadcast_to(ctrl, data.ctrl.shape))
  data = jax.jit(jax.vmap(lambda d: mjx.forward(m, d)))(data)  # the mass matrix, factorised
  _, flops, nbytes = compiled_cost(jax.jit(jax.vmap(lambda d: step(m, d))), data)

  def many(d, step=step):
    return jax.lax.scan(lambda d, _: (jax.vmap(lambda x: step(m, x))(d), None), d, None,
                        length=substeps)[0]

  run = jax.jit(many).lower(data).compile()
  end = jax.block_until_ready(run(data))
  times = []
  for _ in range(3):
    t0 = time.perf_counter()
    jax.block_until_ready(run(data))
    times.append(time.perf_counter() - t0)
  seconds = min(times) / substeps / batch
  apart = ""
  if step is not mjx.step:
    reference = jax.jit(functools.partial(many, step=mjx.step))(data)
    apart = f"  positions {float(jnp.abs(end.qpos - reference.qpos).max()):.1e} m from mjx.step's"
  print(f"  {name:42s} nv={model.nv:3d} {seconds * 1e6:9.3f} us {flops / batch / 1e3:9.0f}"
        f" {nbytes / batch / 1e3:9.0f}{apart}", flush=True)


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  parser.add_argument("--robots", type=int, default=10)
  parser.add_argument("--batch", type=int, default=256)
  parser.add_argument("--substeps", type=int, default=50, help="timed substeps per variant")
  parser.add_argument("--only", nargs="*", help="variant names to run (default: all)")
  args = parser.parse_args(argv)
  params = sj.Params()
  setup = sj.Setup(args.robots, "moving", params.prey_distance_for_label(270))
  w = World(setup, params, sj.Physics())
  keys = jax.random.split(jax.random.key(0), args.batch)
  pose = jax.vmap(lambda k: place_robots(k, w)[0])(keys)
  print(f"{jax.devices()[0].device_kind}: {args.robots} robots, batch {args.batch}; per "
        "trial and MJX substep:")
  print(f"  {'variant':42s} {'':6s} {'time':>12s} {'kFLOP':>9s} {'KB moved':>9s}")
  for name, (overrides, flags, no_act, no_hinge, step) in VARIANTS.items():
    if args.only and name not in args.only:
      continue
    measure(name, setup, params, pose, args.batch, args.substeps, overrides, flags, no_act,
            no_hinge, step)


if __name__ == "__main__":
  main()
