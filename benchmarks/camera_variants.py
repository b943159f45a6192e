"""The camera written other ways, against `perception.camera`: same outputs, other kernels.

    python -m benchmarks.camera_variants --batch 8192 [--out results/bench]

The camera is a large share of the GPU step (docs/performance.md). It does two passes over
(rays x objects): each ray's first hit (a reduction over objects), then each object's rays (four
reductions over rays: seen, nearest distance, the two sums of the circular mean). The variants
change only how those passes are laid out for XLA:

- ``rays minor``: the second pass as (objects, rays) masks reduced along their minor axis;
- ``unrolled first hit``: the first pass as a chain of elementwise minima over the objects (one
  loop kernel, no reduction), the second as committed;
- ``unrolled, rays minor``: both;
- ``fused ...``: `swarmjax.sim.fused_camera`, both passes in one Pallas kernel a robot (Triton on a
  GPU), skipping the objects out of range unless "no cull", with 32, 64, 128 or 256 threads
  (1, 2, 4 or 8 warps) a program,
  and with the objects turned into the observer's frame instead of every ray ("observer frame").

Every variant is checked against the committed camera on the same batch before it is timed:
seen and colour equal, the bearing within 1e-5 rad (the sums over rays may round in another
order), the distance bit for bit where the first pass is kept and within 1e-5 m where it is compiled
apart (the unrolled pass, the fused kernel: the same arithmetic in the same order, but an ulp of
the projection, which the compilers may round differently, becomes about 1e-6 m at a grazing
ray). A
variant that fails to compile or to match is reported and skipped, not fatal. The batch is the
rollout's first step (10 robots round the nest, the prey at 270 cm; ``--r-init`` spreads them),
timed as `stages.py` times its stages.
"""

import argparse
import functools
import json
import os
import time

import jax
import jax.numpy as jnp
import numpy as np

import swarmjax as sj
from benchmarks.stages import batch_start, compiled_cost, timed
from swarmjax.sim import fused_camera
from swarmjax.sim.perception import (
  Objects,
  camera,
  cast_rays,
  objects_seen,
  ray_angles,
  seen_objects,
  visible_to,
)
from swarmjax.sim.trial import make_scene


def first_hit_unrolled(origin, heading, angles, scene, visible):
  """`perception.cast_rays` as elementwise minima over the objects, lowest index on ties."""
  cos, sin = jnp.cos(heading + angles), jnp.sin(heading + angles)  # (R,)
  best = jnp.full(angles.shape, jnp.inf, angles.dtype)
  obj = jnp.zeros(angles.shape, jnp.int32)
  for o in range(scene.centre.shape[0]):
    rel = scene.centre[o] - origin
    along = cos * rel[0] + sin * rel[1]
    half_chord2 = scene.radius[o]**2 - (jnp.sum(rel**2) - along**2)
    hit = visible[o] & (half_chord2 >= 0) & (along > 0)
    d = jnp.where(hit, jnp.maximum(along - jnp.sqrt(jnp.maximum(half_chord2, 0.0)), 0.0), jnp.inf)
    closer = d < best
    best, obj = jnp.where(closer, d, best), jnp.where(closer, o, obj)
  return best, obj


def objects_seen_rays_minor(ray_dist, ray_obj, angles, scene, params) -> Objects:
  """`perception.objects_seen` with its masks laid out (objects, rays), reduced along the rays."""
  n_obj = scene.centre.shape[0]
  returned = ray_dist <= params.d_camera
  hit = returned[None, :] & (ray_obj[None, :] == jnp.arange(n_obj)[:, None])  # (O, R)
  return seen_objects(hit.any(-1), jnp.min(jnp.where(hit, ray_dist[None, :], jnp.inf), axis=-1),
                      jnp.sum(jnp.where(hit, jnp.sin(angles)[None, :], 0.0), axis=-1),
                      jnp.sum(jnp.where(hit, jnp.cos(angles)[None, :], 0.0), axis=-1),
                      scene.colour)


def variant(first_hit, per_object):
  """`perception.camera` with its two passes replaced."""
  def cam(index, pose, scene, params) -> Objects:
    angles = ray_angles(params.camera_bins)
    ray_dist, ray_obj = first_hit(pose[:2], pose[2], angles, scene, visible_to(index, scene))
    return per_object(ray_dist, ray_obj, angles, scene, params)
  return cam


def fused(**options):
  """`swarmjax.sim.fused_camera.camera` with these options."""
  return functools.partial(fused_camera.camera, **options)


# A first hit compiled apart rounds its projection differently by an ulp or so, which the
# cancellation in along - sqrt(r^2 - perp^2) lifts to about 1e-6 m at grazing rays.
DIST_TOLERANCE_M = 1e-5
# name -> (camera, distance tolerance in m: 0 for bit for bit)
VARIANTS = {
    "as committed": (camera, 0.0),
    "rays minor": (variant(cast_rays, objects_seen_rays_minor), 0.0),
    "unrolled first hit": (variant(first_hit_unrolled, objects_seen), DIST_TOLERANCE_M),
    "unrolled, rays minor": (variant(first_hit_unrolled, objects_seen_rays_minor),
                             DIST_TOLERANCE_M),
    "fused": (fused(), DIST_TOLERANCE_M),
    "fused, no cull": (fused(cull=False), DIST_TOLERANCE_M),
    # Named by threads, not warps: the device scripts drop log lines with that word in them.
    "fused, 256 threads": (fused(num_warps=8), DIST_TOLERANCE_M),
    "fused, 64 threads": (fused(num_warps=2), DIST_TOLERANCE_M),
    "fused, 32 threads": (fused(num_warps=1), DIST_TOLERANCE_M),
    "fused, observer frame": (fused(observer_frame=True), DIST_TOLERANCE_M),
}


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  parser.add_argument("--robots", type=int, default=10)
  parser.add_argument("--batch", type=int, default=256)
  parser.add_argument("--repeats", type=int, default=7)
  parser.add_argument("--r-init", type=float, default=sj.Params().r_init,
                      help="placement radius (m): larger spreads the robots, fewer in range")
  parser.add_argument("--only", nargs="+", default=None, choices=list(VARIANTS),
                      help="time these variants only (the committed camera is the reference)")
  parser.add_argument("--out", default=None, help="folder for a JSON of the timings")
  args = parser.parse_args(argv)
  params, physics = sj.Params(r_init=args.r_init), sj.Physics()
  setup = sj.Setup(args.robots, "moving", params.prey_distance_for_label(270.0))
  w, _, _, pose, ctrl, _, _ = batch_start(setup, params, physics, args.batch)

  def batched(cam):
    def one_trial(pose, ctrl):
      scene = make_scene(pose, ctrl, w)
      return jax.vmap(cam, in_axes=(0, 0, None, None))(jnp.arange(w.n_robots), pose, scene,
                                                      params)
    return jax.jit(jax.vmap(one_trial))

  device = jax.devices()[0].device_kind
  print(f"{device}: camera of {args.robots} robots, batch {args.batch}, r_init {args.r_init} m, "
        f"per trial:")
  reference = jax.device_get(batched(camera)(pose, ctrl))
  kept = jax.device_get(batched(fused_camera.object_table)(pose, ctrl))[:, :, fused_camera.KEEP]
  print(f"  objects in range a robot: {kept.sum(-1).mean():.2f} of {w.n_robots + 1}")
  rows = []
  for name, (cam, dist_tol) in VARIANTS.items():
    if args.only and name != "as committed" and name not in args.only:
      continue
    try:
      fn = batched(cam)
      out = jax.device_get(fn(pose, ctrl))
      for field in ("seen", "colour"):
        np.testing.assert_array_equal(getattr(out, field), getattr(reference, field))
      seen = reference.seen
      np.testing.assert_allclose(out.dist[seen], reference.dist[seen], rtol=0, atol=dist_tol)
      np.testing.assert_allclose(out.bearing, reference.bearing, atol=1e-5)
      compiled, flops, nbytes = compiled_cost(fn, pose, ctrl)
      t = timed(compiled, pose, ctrl, repeats=args.repeats) / args.batch
    except Exception as error:  # noqa: BLE001  (a variant's failure is a result to report)
      message = f"{type(error).__name__}: {' '.join(str(error).split())[:400]}"
      rows.append({"variant": name, "error": message})
      print(f"  {name:22s} FAILED {message}")
      continue
    diffs = {f"max_{f}_difference": float(np.abs(getattr(out, f)[seen]
                                                 - getattr(reference, f)[seen]).max())
             for f in ("bearing", "dist")}
    fusions = compiled.as_text().count(" fusion(")
    rows.append({"variant": name, "us_per_trial": t * 1e6, "mflop_per_trial": flops / args.batch
                 / 1e6, "kb_per_trial": nbytes / args.batch / 1e3, "fusions": fusions, **diffs})
    print(f"  {name:22s} {t * 1e6:9.3f} us  {flops / args.batch / 1e6:6.3f} MFLOP  "
          f"{nbytes / args.batch / 1e3:7.1f} KB  {fusions:3d} fusions  bearing within "
          f"{diffs['max_bearing_difference']:.1e} rad, distance {diffs['max_dist_difference']:.1e}"
          f" m")
  if args.out:
    os.makedirs(args.out, exist_ok=True)
    stamp = time.strftime("%Y%m%dT%H%M%S")
    path = os.path.join(args.out, f"camera_variants-{stamp}.json")
    with open(path, "w") as f:
      json.dump({"device": device, "robots": args.robots, "batch": args.batch,
                 "r_init_m": args.r_init,
                 "commit": os.environ.get("SWARMJAX_GIT_COMMIT", "unknown"), "rows": rows},
                f, indent=1)
    print(f"wrote {path}")


if __name__ == "__main__":
  main()
