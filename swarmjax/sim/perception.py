"""Perception: the occluding 360-ray camera, per-object extraction with noise, proximity sensors.

All functions here look from one robot (the observer) at every object of the scene; the trial
vmaps them over robots. The scene's objects are indexed ``0..n-1`` for the robots, ``n`` for the
nest, ``n + 1`` for the prey (an absent prey is masked out) and from ``n + 2`` on for the
obstacles. An obstacle, like a wall, has no colour (``Colour.NONE``): it returns rays and hides
what lies behind it, but the camera reports only what shows a colour.

Perceived distance is from the observer's centre to the nearest point of the other object's
perimeter (docs/model.md, section 1), which is what the first hit of a camera ray returns.
"""

import dataclasses
from typing import Optional

import jax
import jax.numpy as jnp

from swarmjax.sim.arena import wall_distance
from swarmjax.sim.codes import N_COLOURS, Colour
from swarmjax.sim.params import Params


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Scene:
  """Everything a camera can see, for one trial.

  centre: (n_obj, 2) object centres; radius: (n_obj,); colour: (n_obj,) int colour codes as
  shown to others (LED colour for robots, NONE for obstacles); present: (n_obj,) bool (False for
  an absent prey); walls: (n_walls, 3) the arena's walls (swarmjax.sim.arena), or None.
  """

  centre: jax.Array
  radius: jax.Array
  colour: jax.Array
  present: jax.Array
  walls: Optional[jax.Array] = None


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Objects:
  """What one observer perceives, per scene object (all arrays (n_obj,)).

  seen: at least one camera ray returned the object; dist: smallest returned distance (m);
  bearing: circular mean of the angles of the rays that returned it, relative to the observer's
  heading, counter-clockwise positive (rad); colour: perceived colour code (NONE if unseen).
  """

  seen: jax.Array
  dist: jax.Array
  bearing: jax.Array
  colour: jax.Array


def ray_angles(n_rays: int) -> jax.Array:
  """Evenly spaced ray directions relative to the heading, starting straight ahead."""
  return jnp.arange(n_rays) * (2 * jnp.pi / n_rays)


def cast_rays(origin, heading, angles, scene: Scene, visible):
  """First hit of each ray from ``origin`` against the circles of the scene.

  angles: (n_rays,) relative to ``heading``; visible: (n_obj,) bool mask of hittable objects.
  Returns (dist, obj): (n_rays,) distance to the first perimeter hit (inf on a miss) and the
  index of the object hit (-1 where a wall is nearer).
  """
  cos, sin = jnp.cos(heading + angles)[:, None], jnp.sin(heading + angles)[:, None]  # (R, 1)
  rel = scene.centre - origin  # (O, 2)
  # (R, O) projection of each centre on each ray, written elementwise (not as a matrix product)
  # so that XLA fuses it with the reductions below and never stores an (R, O) array.
  along = cos * rel[None, :, 0] + sin * rel[None, :, 1]
  perp2 = jnp.sum(rel**2, -1)[None, :] - along**2
  half_chord2 = scene.radius[None, :]**2 - perp2
  hits = visible[None, :] & (half_chord2 >= 0) & (along > 0)
  dist = jnp.where(hits, jnp.maximum(along - jnp.sqrt(jnp.maximum(half_chord2, 0.0)), 0.0),
                   jnp.inf)
  obj, nearest = jnp.argmin(dist, axis=-1), jnp.min(dist, axis=-1)
  if scene.walls is None or scene.walls.shape[0] == 0:
    return nearest, obj
  wall = wall_distance(origin, heading + angles, scene.walls)
  return jnp.minimum(nearest, wall), jnp.where(wall <= nearest, -1, obj)  # as the fused kernel


def visible_to(index, scene: Scene) -> jax.Array:
  """(n_obj,) bool: the objects robot ``index``'s rays can hit (present, and not itself)."""
  return scene.present & (jnp.arange(scene.centre.shape[0]) != index)


def seen_objects(seen, nearest, sum_sin, sum_cos, colour) -> Objects:
  """Objects from per-object reductions over the rays that return each object (all (n_obj,)):
  whether any does, the nearest distance they return, the sums of their angles' sines and
  cosines (whose direction is the bearing) and the object's colour; unseen: inf, 0, NONE. An
  object without colour (an obstacle) is never seen."""
  seen = seen & (colour != Colour.NONE)
  return Objects(seen=seen, dist=jnp.where(seen, nearest, jnp.inf),
                 bearing=jnp.where(seen, jnp.arctan2(sum_sin, sum_cos), 0.0),
                 colour=jnp.where(seen, colour, Colour.NONE))


def camera(index, pose, scene: Scene, params: Params) -> Objects:
  """Noise-free camera of robot ``index`` at ``pose`` (3,) = (x, y, heading)."""
  visible = visible_to(index, scene)
  angles = ray_angles(params.camera_bins)
  ray_dist, ray_obj = cast_rays(pose[:2], pose[2], angles, scene, visible)
  return objects_seen(ray_dist, ray_obj, angles, scene, params)


def objects_seen(ray_dist, ray_obj, angles, scene: Scene, params: Params) -> Objects:
  """Per object, from each ray's first hit ``cast_rays`` (R,) at ``angles`` (R,): the rays
  that return it within the camera's range, their nearest distance and circular mean angle."""
  n_obj = scene.centre.shape[0]
  returned = ray_dist <= params.d_camera
  hit = returned[:, None] & (ray_obj[:, None] == jnp.arange(n_obj)[None, :])  # (R, O)
  # Sums over the rays as masked reductions (fused), not as matrix products.
  return seen_objects(hit.any(0), jnp.min(jnp.where(hit, ray_dist[:, None], jnp.inf), axis=0),
                      jnp.sum(jnp.where(hit, jnp.sin(angles)[:, None], 0.0), axis=0),
                      jnp.sum(jnp.where(hit, jnp.cos(angles)[:, None], 0.0), axis=0),
                      scene.colour)


def add_camera_noise(key, objects: Objects, palette, params: Params) -> Objects:
  """Gaussian distance noise (sd proportional to distance) and random colour misreadings.

  palette: (N_COLOURS,) bool, the colours that exist in this world (a misread colour is drawn
  uniformly among those other than the true one).
  """
  k_dist, k_flip, k_pick = jax.random.split(key, 3)
  n_obj = objects.seen.shape[0]
  scale = 1 + params.camera_distance_noise * jax.random.normal(k_dist, (n_obj,))
  dist = jnp.where(objects.seen, objects.dist * jnp.maximum(scale, 0.0), jnp.inf)
  flip = objects.seen & (jax.random.uniform(k_flip, (n_obj,)) < params.camera_colour_noise)
  # Uniform choice among the palette's other colours: argmax of random scores over the allowed.
  scores = jax.random.uniform(k_pick, (n_obj, N_COLOURS))
  allowed = palette[None, :] & (jnp.arange(N_COLOURS)[None, :] != objects.colour[:, None])
  misread = jnp.argmax(jnp.where(allowed, scores, -1.0), axis=-1)
  colour = jnp.where(flip, misread, objects.colour)
  return dataclasses.replace(objects, dist=dist, colour=colour)


def proximity(index, pose, scene: Scene, params: Params) -> jax.Array:
  """Noise-free proximity activations (n_proximity,) in [0, 1] of robot ``index``.

  Sensor j looks along ``2 pi j / n_proximity`` from the heading; its activation falls linearly
  from 1 at contact to 0 at ``proximity_range`` from the body edge.
  """
  dist, _ = cast_rays(pose[:2], pose[2], ray_angles(params.n_proximity), scene,
                      visible_to(index, scene))
  gap = dist - params.r_sbot
  return jnp.clip(1 - gap / params.proximity_range, 0.0, 1.0)


def add_proximity_noise(key, activation, params: Params) -> jax.Array:
  noise = params.proximity_noise * jax.random.normal(key, activation.shape)
  return jnp.clip(activation + noise, 0.0, 1.0)
