"""The camera as one fused kernel (Pallas): `perception.camera`'s two passes in registers.

`perception.camera` is two XLA passes over a (rays x objects) grid per observer: each ray's
first hit, then each object's rays. On the GPU they are the step's three largest kernels, and
the grid between them travels through memory. Here one program per observer keeps its rays in
one vector (the ray count rounded up to a power of two, the spare lanes masked) and walks the
objects twice: the first walk keeps each ray's nearest hit and its object (strict ``<``, so the
lowest index wins a tie, as ``argmin``'s), the second sums each object's rays. An object whose
rim lies beyond the camera's range (by more than ``CULL_MARGIN_M``) is skipped in both walks: no
ray can return it, and it cannot occlude an object that a ray returns within range, since every
hit on it lies farther. A ray's walk starts from its distance to the nearest wall (an arena's;
infinite without one), so that only a nearer object can claim it. The arithmetic of a hit is
`perception.cast_rays`' own, in its order.

On a GPU the kernel is lowered by Pallas' Triton backend; elsewhere it runs in Pallas' interpret
mode (XLA ops, slow: for tests). ``Physics.camera`` chooses it ("fused"); the default "auto"
runs it on a GPU, where it passes the equivalence rule (on an H100 the step runs 1.30x faster
with it, its distances equal to XLA's bit for bit; docs/performance.md).
"""

import functools

import jax
import jax.numpy as jnp
from jax.experimental import pallas as pl
from jax.experimental.pallas import triton as plt

from swarmjax.sim.arena import wall_distance
from swarmjax.sim.params import Params
from swarmjax.sim.perception import Objects, Scene, ray_angles, seen_objects, visible_to
from swarmjax.sim.physics import FUSED_CAMERA_BACKEND

# An object is skipped when its nearest rim point lies this far (m) beyond d_camera: float32
# rounding of a hit at the camera's range is about 1e-7 m, so no returned ray is lost.
CULL_MARGIN_M = 1e-4
# Rows of the per-observer object table the kernel reads (OBJECT_ROWS, padded objects); KEEP:
# 1 where a ray can return the object.
_X, _Y, _D2, _R2, KEEP = range(5)
OBJECT_ROWS = 8
# Rows of the kernel's output (4, padded objects): rays returned, nearest, sums of sin and cos.
_COUNT, _NEAREST, _SIN, _COS = range(4)


def _pow2(n: int) -> int:
  return 1 << max(0, int(n - 1).bit_length())


def _kernel(rays_ref, heading_ref, table_ref, out_ref, *, n_obj: int, n_rays: int,
            d_camera: float, cull: bool, observer_frame: bool, walls: bool):
  """One observer. rays_ref (4, R): each ray's angle from the heading, its sine and cosine, and
  (where ``walls``) its distance to the nearest wall, which a hit must beat; heading_ref (1,);
  table_ref (OBJECT_ROWS, O) -> out_ref (4, O). R and O are powers of two: lanes from ``n_rays``
  and objects from ``n_obj`` on are padding. ``observer_frame``: the table's x, y are already
  turned into the observer's frame, so the rays' directions are the table's and no lane takes a
  sine or cosine."""
  angles = rays_ref[0, :]
  if observer_frame:
    cos, sin = rays_ref[2, :], rays_ref[1, :]
  else:
    heading = heading_ref[0]
    cos, sin = jnp.cos(heading + angles), jnp.sin(heading + angles)
  lanes = jnp.arange(angles.shape[0]) < n_rays

  def skip_unless(keep, update, carry):
    return jax.lax.cond(keep, update, lambda c: c, carry) if cull else update(carry)

  def first_hit(o, carry):
    def update(carry):
      best, obj = carry
      x, y = table_ref[_X, o], table_ref[_Y, o]
      along = cos * x + sin * y
      perp2 = table_ref[_D2, o] - along**2
      half_chord2 = table_ref[_R2, o] - perp2
      hits = lanes & (table_ref[KEEP, o] > 0) & (half_chord2 >= 0) & (along > 0)
      dist = jnp.where(hits, jnp.maximum(along - jnp.sqrt(jnp.maximum(half_chord2, 0.0)), 0.0),
                       jnp.inf)
      closer = dist < best
      return jnp.where(closer, dist, best), jnp.where(closer, o, obj)
    return skip_unless(table_ref[KEEP, o] > 0, update, carry)

  start = rays_ref[3, :] if walls else jnp.full(angles.shape, jnp.inf, jnp.float32)
  best, obj = jax.lax.fori_loop(0, n_obj, first_hit,
                                (start, jnp.full(angles.shape, -1, jnp.int32)))
  returned = best <= d_camera
  sin_rel, cos_rel = rays_ref[1, :], rays_ref[2, :]
  slots = jnp.arange(out_ref.shape[1])

  def per_object(o, carry):
    def update(carry):
      count, nearest, sum_sin, sum_cos = carry
      mine = returned & (obj == o)
      here = slots == o
      return (jnp.where(here, jnp.sum(jnp.where(mine, 1.0, 0.0)), count),
              jnp.where(here, jnp.min(jnp.where(mine, best, jnp.inf)), nearest),
              jnp.where(here, jnp.sum(jnp.where(mine, sin_rel, 0.0)), sum_sin),
              jnp.where(here, jnp.sum(jnp.where(mine, cos_rel, 0.0)), sum_cos))
    return skip_unless(table_ref[KEEP, o] > 0, update, carry)

  zero = jnp.zeros(out_ref.shape[1], jnp.float32)
  count, nearest, sum_sin, sum_cos = jax.lax.fori_loop(
      0, n_obj, per_object, (zero, jnp.full_like(zero, jnp.inf), zero, zero))
  out_ref[_COUNT, :] = count
  out_ref[_NEAREST, :] = nearest
  out_ref[_SIN, :] = sum_sin
  out_ref[_COS, :] = sum_cos


def object_table(index, pose, scene: Scene, params: Params,
                 observer_frame: bool = False) -> jax.Array:
  """(OBJECT_ROWS, O) per-observer table: relative x, y (turned by minus the heading where
  ``observer_frame``), squared distance and radius, and whether a ray can return the object
  (visible, rim within range); O padded to a power of 2."""
  n_obj = scene.centre.shape[0]
  rel = scene.centre - pose[:2]
  d2 = jnp.sum(rel**2, -1)  # as perception.cast_rays computes it
  if observer_frame:
    c, s = jnp.cos(pose[2]), jnp.sin(pose[2])
    rel = jnp.stack([c * rel[:, 0] + s * rel[:, 1], c * rel[:, 1] - s * rel[:, 0]], -1)
  in_range = jnp.sqrt(d2) - scene.radius <= params.d_camera + CULL_MARGIN_M
  rows = jnp.stack([rel[:, 0], rel[:, 1], d2, scene.radius**2,
                    (visible_to(index, scene) & in_range).astype(rel.dtype)])
  return jnp.pad(rows, ((0, OBJECT_ROWS - rows.shape[0]), (0, _pow2(n_obj) - n_obj)))


def camera(index, pose, scene: Scene, params: Params, cull: bool = True, num_warps: int = 4,
           observer_frame: bool = False, interpret=None) -> Objects:
  """`perception.camera` of robot ``index`` at ``pose`` (3,), as one kernel.

  cull: skip objects out of range (the default; False walks every object, for comparison).
  observer_frame: turn the objects into the robot's frame once instead of turning every ray
  (no sine or cosine a lane; other float32 rounding, for comparison).
  num_warps: warps a program (Triton's; a program holds one observer's rays).
  interpret: Pallas' interpret mode; None picks it on any backend but FUSED_CAMERA_BACKEND (a GPU).
  """
  n_obj, n_rays = scene.centre.shape[0], params.camera_bins
  if interpret is None:
    interpret = jax.default_backend() != FUSED_CAMERA_BACKEND
  angles = ray_angles(n_rays).astype(pose.dtype)
  walls = scene.walls is not None and scene.walls.shape[0] > 0
  wall = (wall_distance(pose[:2], pose[2] + angles, scene.walls) if walls
          else jnp.zeros_like(angles))
  rays = jnp.pad(jnp.stack([angles, jnp.sin(angles), jnp.cos(angles), wall]),
                 ((0, 0), (0, _pow2(n_rays) - n_rays)))
  table = object_table(index, pose, scene, params, observer_frame)
  kernel = functools.partial(_kernel, n_obj=n_obj, n_rays=n_rays,
                             d_camera=float(params.d_camera), cull=cull,
                             observer_frame=observer_frame, walls=walls)
  out = pl.pallas_call(
      kernel, out_shape=jax.ShapeDtypeStruct((4, table.shape[1]), pose.dtype),
      interpret=interpret,
      compiler_params=None if interpret else plt.CompilerParams(num_warps=num_warps),
      name="fused_camera")(rays, pose[2:3], table)[:, :n_obj]
  return seen_objects(out[_COUNT] > 0, out[_NEAREST], out[_SIN], out[_COS], scene.colour)


def gpu_lowering_text(n_robots: int, params: Params, n_walls: int = 0, **options) -> str:
  """StableHLO of the kernel lowered for CUDA (Pallas' Triton lowering runs on any host), vmapped
  over robots and a batch of 2 trials: the check, without a GPU, that Triton takes every op.
  n_walls: the scene's walls (their path through the kernel); options: `camera`'s own (cull,
  observer_frame, num_warps)."""
  from jax import export  # noqa: PLC0415  (only this check needs it)

  n_obj = n_robots + 2
  scene = Scene(centre=jax.ShapeDtypeStruct((2, n_obj, 2), jnp.float32),
                radius=jax.ShapeDtypeStruct((2, n_obj), jnp.float32),
                colour=jax.ShapeDtypeStruct((2, n_obj), jnp.int32),
                present=jax.ShapeDtypeStruct((2, n_obj), bool),
                walls=jax.ShapeDtypeStruct((2, n_walls, 3), jnp.float32) if n_walls else None)
  pose = jax.ShapeDtypeStruct((2, n_robots, 3), jnp.float32)

  def trial(pose, scene):
    cam = functools.partial(camera, params=params, interpret=False, **options)
    return jax.vmap(cam, in_axes=(0, 0, None))(jnp.arange(n_robots), pose, scene)

  lowered = export.export(
      jax.jit(jax.vmap(trial)), platforms=["cuda"],
      disabled_checks=[export.DisabledSafetyCheck.custom_call("__gpu$xla.gpu.triton")])
  return lowered(pose, scene).mlir_module()

