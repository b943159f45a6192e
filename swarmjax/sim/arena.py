"""The environment beyond the thesis's empty plane: the arena's walls and static obstacles.

A wall is a line of the plane held as ``(nx, ny, offset)``: its outward unit normal and its
distance from the nest's centre, the robots living where ``n . x < offset``. A square arena
(``Params.arena``) has four, a circular one ``ARENA_CIRCLE_SIDES`` tangent to its circle, so that
every point nearer the nest than ``Params.arena_size`` lies inside either. In the MJX scene a wall
is a plane geom; to the camera and the proximity sensors it is a line that returns their rays
and hides what lies behind it, with no colour of its own.

An obstacle is a static cylinder of radius ``Params.r_obstacle``: a sphere of the MJX scene (as
a robot's body is) and a circle without colour for the sensors. A trial draws its
``Setup.n_obstacles`` obstacles from its seed alone (a stream of their own, so a robot's start
is the same with or without them, and every cell of a grid meets the same field), uniformly over
the annulus between the start disc and ``Params.obstacle_field``, each at least
``Params.obstacle_gap`` clear of the prey, the walls and the others and beyond the start disc
(the disc the robots' centres start in).
"""

import math

import jax
import jax.numpy as jnp
import numpy as np

from swarmjax.checks import require
from swarmjax.sim.params import Params

ARENA_CIRCLE_SIDES = 32  # walls of a circular arena (a regular polygon round its circle)
OBSTACLE_STREAM = 0x0B57  # folded into a trial's placement key for its obstacles
OBSTACLE_CANDIDATES = 64  # rejection-sampling candidates per obstacle
# The most of the obstacle field's area the obstacles, each with half the gap round it, may
# cover (random sequential placement jams near 55%).
MAX_OBSTACLE_COVER = 0.35


def walls(params: Params) -> np.ndarray:
  """(n_walls, 3) walls of ``params.arena`` as (outward normal x, y, offset); (0, 3) for none."""
  sides = {"none": 0, "square": 4, "circle": ARENA_CIRCLE_SIDES}[params.arena]
  angle = 2 * np.pi * np.arange(sides) / max(sides, 1)
  return np.stack([np.cos(angle), np.sin(angle), np.full(sides, params.arena_size)], -1)


def wall_distance(origin, directions, wall: jax.Array) -> jax.Array:
  """(R,) distance from ``origin`` (2,) along each absolute direction ``directions`` (R,) to the
  first wall it meets (inf where it meets none; 0 from behind a wall)."""
  normal = wall[None, :, :2]  # (1, W, 2)
  facing = (jnp.cos(directions)[:, None] * normal[..., 0]
            + jnp.sin(directions)[:, None] * normal[..., 1])
  ahead = wall[None, :, 2] - (normal[..., 0] * origin[0] + normal[..., 1] * origin[1])
  t = jnp.where(facing > 0, jnp.maximum(ahead, 0.0) / jnp.where(facing > 0, facing, 1.0), jnp.inf)
  return t.min(-1)


def wall_gaps(xy, radius, wall) -> jax.Array:
  """(n, n_walls) signed gap between each circle (centres (n, 2), radii (n,) or scalar) and each
  wall (negative: the circle crosses it)."""
  wall = jnp.asarray(wall, xy.dtype)
  return wall[None, :, 2] - xy @ wall[:, :2].T - jnp.asarray(radius)[..., None]


def field(n_robots: int, params: Params) -> tuple:
  """(inner, outer) radii of the annulus that holds the obstacles' centres."""
  inner = params.placement_radius(n_robots) + params.obstacle_gap + params.r_obstacle
  return inner, params.obstacle_field


def check(n_robots: int, n_obstacles: int, prey, params: Params) -> None:
  """Refuses walls that would cut the start disc or the prey, and an obstacle field too small
  or too crowded to draw; ``prey`` (2,) is the prey's centre or None."""
  if params.arena != "none":
    start = params.placement_radius(n_robots) + params.r_sbot
    require(start < params.arena_size,
            f"the start disc ({start:.3f} m with a robot's radius) reaches the arena's walls "
            f"(arena_size={params.arena_size} m): raise arena_size")
    if prey is not None:
      reach = float(np.hypot(*prey)) + params.r_prey
      require(reach < params.arena_size,
              f"the prey reaches {reach:.3f} m from the nest's centre, beyond the arena's walls "
              f"(arena_size={params.arena_size} m): raise arena_size")
  if n_obstacles:
    inner, outer = field(n_robots, params)
    require(outer > inner,
            f"no room for obstacles: their centres lie between {inner:.3f} m (start disc, gap "
            f"and radius) and obstacle_field={outer} m; raise obstacle_field")
    area = math.pi * (outer**2 - inner**2)
    cover = n_obstacles * math.pi * (params.r_obstacle + params.obstacle_gap / 2)**2 / area
    require(cover <= MAX_OBSTACLE_COVER,
            f"{n_obstacles} obstacles of radius {params.r_obstacle} m with {params.obstacle_gap} m "
            f"between them cover {cover:.0%} of the field between {inner:.3f} and {outer} m "
            f"(at most {MAX_OBSTACLE_COVER:.0%}): raise obstacle_field or draw fewer")


def place_obstacles(key, n_robots: int, n_obstacles: int, prey, params: Params) -> tuple:
  """(centres (n_obstacles, 2), failed) of a trial's obstacles from its placement ``key``:
  random sequential placement in the field (``field``); ``prey`` (2,) the prey's centre, far away
  when absent. ``failed``: some obstacle found no free spot among its candidates."""
  if n_obstacles == 0:
    return jnp.zeros((0, 2)), jnp.asarray(False)
  inner, outer = field(n_robots, params)
  keys = jax.random.split(jax.random.fold_in(key, OBSTACLE_STREAM), n_obstacles)
  r_o, gap = params.r_obstacle, params.obstacle_gap
  wall = walls(params)

  def place(i, carry):
    centres, failed = carry
    k_r, k_a = jax.random.split(keys[i])
    r = jnp.sqrt(jax.random.uniform(k_r, (OBSTACLE_CANDIDATES,), minval=inner**2,
                                    maxval=outer**2))
    a = 2 * jnp.pi * jax.random.uniform(k_a, (OBSTACLE_CANDIDATES,))
    cand = jnp.stack([r * jnp.cos(a), r * jnp.sin(a)], -1)
    ok = jnp.linalg.norm(cand - prey, axis=-1) >= params.r_prey + r_o + gap
    others = jnp.linalg.norm(cand[:, None] - centres[None], axis=-1)
    placed = jnp.arange(n_obstacles) < i
    ok &= jnp.all(~placed[None] | (others >= 2 * r_o + gap), axis=-1)
    if wall.shape[0]:
      ok &= jnp.all(wall_gaps(cand, r_o, wall) >= gap, axis=-1)
    centres = centres.at[i].set(cand[jnp.argmax(ok)])
    return centres, failed | ~ok.any()

  return jax.lax.fori_loop(0, n_obstacles, place,
                           (jnp.zeros((n_obstacles, 2)), jnp.asarray(False)))
