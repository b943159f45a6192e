"""Walls and obstacles (swarmjax.sim.arena): bodies stop at them within the overlap bound, the
fast stages treat them as MJX does, the sensors see them (the camera only as occluders), the
draw keeps its clearances and follows the seed alone, and crowded or cut setups are refused."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from swarmjax.sim import arena, fused_camera, mjx_stages, world
from swarmjax.sim.batch import run_batch, run_scenario
from swarmjax.sim.controller import initial_controller
from swarmjax.sim.params import Params
from swarmjax.sim.perception import proximity
from swarmjax.sim.physics import MAX_OVERLAP_M, Physics
from swarmjax.sim.setup import Setup
from swarmjax.sim.trial import World, make_scene, observe

P = Params(arena="square", arena_size=1.0)
MJX_OWN_STEP = Physics(mass_matrix="recomputed", transmission="mjx", constraint="mjx")


def drive(pose, wheels, n_steps, obstacles, physics=Physics(), params=P):
  """Constant wheel speeds in a scene with walls and ``obstacles`` (k, 2); returns (final data,
  each control step's smallest gap)."""
  setup = Setup(len(pose), "static", n_obstacles=len(obstacles))
  _, m = world.build_model(setup, params, physics)
  m = world.with_obstacles(m, jnp.asarray(obstacles, jnp.float32))
  step = jax.jit(lambda d, w: world.physics_step(m, d, w, params, physics))
  data = world.initial_data(m, jnp.asarray(pose, jnp.float32))
  gaps = []
  for _ in range(n_steps):
    data, gap = step(data, jnp.asarray(wheels, jnp.float32))
    gaps.append(float(gap))
  return data, np.array(gaps)


# Robot 0 drives at the wall x = 1 m, robot 1 into the obstacle at (0, 0.6), robot 2 into the
# corner (1, -1) at full speed for 10 s.
POSE = [[0.6, 0.3, 0.0], [0.0, 0.2, np.pi / 2], [0.5, -0.5, -np.pi / 4]]
OBSTACLE = [[0.0, 0.6]]


@pytest.mark.slow
def test_robots_driven_into_a_wall_an_obstacle_and_a_corner_stop_within_the_bound():
  data, gaps = drive(POSE, np.ones((3, 2)), 100, OBSTACLE)
  assert gaps[:3].min() > 0 and gaps.min() > -MAX_OVERLAP_M
  xy = np.asarray(world.pose(data))[:, :2]
  assert xy[0, 0] < P.arena_size - P.r_sbot + MAX_OVERLAP_M
  assert np.linalg.norm(xy[1] - OBSTACLE[0]) > P.r_obstacle + P.r_sbot - MAX_OVERLAP_M
  assert xy[2, 0] < 1 - P.r_sbot + MAX_OVERLAP_M and xy[2, 1] > -1 + P.r_sbot - MAX_OVERLAP_M
  assert gaps[-20:].max() < 0.01  # each one is still pressed against what it drove into


@pytest.mark.slow
def test_the_default_step_gives_mjx_s_trajectory_with_walls_and_obstacles():
  wheels = [[1.0, 1.0], [1.0, 0.8], [0.7, 1.0]]
  fast, gaps_fast = drive(POSE, wheels, 80, OBSTACLE)
  own, gaps_own = drive(POSE, wheels, 80, OBSTACLE, MJX_OWN_STEP)
  assert gaps_own.min() < 0.003
  np.testing.assert_allclose(np.asarray(fast.qpos), np.asarray(own.qpos), atol=1e-4)
  np.testing.assert_allclose(gaps_fast, gaps_own, atol=1e-5)


@pytest.mark.slow
def test_the_gaps_read_at_walls_and_obstacles_are_mjx_s_contact_distances():
  setup = Setup(3, "static", n_obstacles=1)
  _, m = world.build_model(setup, P, MJX_OWN_STEP)
  m = world.with_obstacles(m, jnp.asarray(OBSTACLE, jnp.float32))
  pose = jnp.asarray([[0.95, 0.3, 0.0], [0.0, 0.44, 1.0], [0.94, -0.945, 0.0]], jnp.float32)
  d = mjx_stages.collision_driver.collision(
      m.model, mjx_stages.smooth.kinematics(m.model, world.initial_data(m, pose)))
  pairs = world.contact_pairs(m.model)
  ours = dict(zip(map(frozenset, pairs.tolist()),
                  np.asarray(world.pair_gaps(m.model, d, pairs))))
  c = d._impl.contact
  theirs = dict(zip(map(frozenset, np.asarray(c.geom).tolist()), np.asarray(c.dist)))
  touching = {k: v for k, v in theirs.items() if v < 0.01}
  assert len(touching) >= 4  # a wall, the obstacle, the corner's two walls
  for key, dist in touching.items():
    assert ours[key] == pytest.approx(dist, abs=1e-6)


def scene_of(pose, w: World, obstacles):
  pose = jnp.asarray(pose, jnp.float32)
  ctrl = initial_controller(len(pose))
  return pose, make_scene(pose, ctrl, w, jnp.asarray(obstacles, jnp.float32))


def test_an_obstacle_between_two_robots_hides_one_from_the_other_and_is_never_seen():
  w = World(Setup(2, "static", n_obstacles=1), Params().noise_free(), Physics(camera="xla"))
  pose = [[0.8, 0.0, 0.0], [1.2, 0.0, np.pi]]
  for obstacle, sees_other in (([[1.0, 0.0]], False), ([[1.0, 0.3]], True)):
    p, scene = scene_of(pose, w, obstacle)
    seen = np.asarray(observe(p, scene, w).seen)
    assert seen[0, 1] == sees_other and seen[1, 0] == sees_other
    assert not seen[:, -1].any()  # the obstacle itself shows no colour


def test_walls_return_the_sensors_rays_without_being_seen():
  params = dataclasses.replace(P, arena_size=0.7, proximity_noise=0.0)
  w = World(Setup(1, "static"), params, Physics(camera="xla"))
  pose, scene = scene_of([[0.55, 0.0, 0.0]], w, np.zeros((0, 2)))
  activation = np.asarray(proximity(0, pose[0], scene, params))
  gap = 0.7 - 0.55 - params.r_sbot
  assert activation[0] == pytest.approx(1 - gap / params.proximity_range, abs=1e-5)
  assert activation[len(activation) // 2] == 0  # towards the nest, 0.37 m from its rim
  dist = np.asarray(arena.wall_distance(jnp.zeros(2), jnp.asarray([0.0, np.pi / 4, np.pi]),
                                        jnp.asarray(arena.walls(P), jnp.float32)))
  np.testing.assert_allclose(dist, [1.0, np.sqrt(2), 1.0], rtol=1e-6)
  seen = np.asarray(observe(pose, scene, w).seen)
  assert seen[0, 1] and seen.shape[1] == 3  # the nest is seen; walls add no object


def test_a_wall_hides_what_lies_behind_it():
  # A robot outside a small circular arena, seen from inside, is hidden by the wall between.
  params = Params(arena="circle", arena_size=0.7).noise_free()
  w = World(Setup(2, "static"), params, Physics(camera="xla"))
  pose, scene = scene_of([[0.4, 0.0, 0.0], [0.85, 0.0, np.pi]], w, np.zeros((0, 2)))
  assert not np.asarray(observe(pose, scene, w).seen)[0, 1]
  open_plane = World(Setup(2, "static"), Params().noise_free(), Physics(camera="xla"))
  pose, scene = scene_of([[0.4, 0.0, 0.0], [0.85, 0.0, np.pi]], open_plane, np.zeros((0, 2)))
  assert np.asarray(observe(pose, scene, open_plane).seen)[0, 1]


@pytest.mark.slow
def test_the_fused_camera_sees_walls_and_obstacles_as_xla_s_does():
  params = Params(arena="circle", arena_size=0.9).noise_free()
  w = World(Setup(4, "static", n_obstacles=3), params, Physics(camera="xla"))
  rng = np.random.default_rng(0)
  for _ in range(3):
    pose = np.concatenate([rng.uniform(-0.6, 0.6, (4, 2)), rng.uniform(-3, 3, (4, 1))], 1)
    p, scene = scene_of(pose, w, rng.uniform(-0.7, 0.7, (3, 2)))
    xla = observe(p, scene, w)
    fused = jax.vmap(fused_camera.camera, in_axes=(0, 0, None, None))(
        jnp.arange(4), p, scene, params)
    np.testing.assert_array_equal(np.asarray(fused.seen), np.asarray(xla.seen))
    np.testing.assert_allclose(np.asarray(fused.dist), np.asarray(xla.dist), rtol=1e-6)
    np.testing.assert_allclose(np.asarray(fused.bearing), np.asarray(xla.bearing), atol=1e-5)


def field_of(seed, n_robots=10, n_obstacles=20, params=Params(), prey=(2.04, 0.0)):
  key = jax.random.split(jax.random.key(seed))[0]
  centres, failed = arena.place_obstacles(key, n_robots, n_obstacles, jnp.asarray(prey), params)
  return np.asarray(centres), bool(failed)


def test_obstacles_keep_their_clearances_and_follow_the_seed_alone():
  params = Params(arena="square", arena_size=3.2)
  inner, outer = arena.field(10, params)
  for seed in range(5):
    centres, failed = field_of(seed, params=params)
    assert not failed
    r = np.linalg.norm(centres, axis=-1)
    assert (r >= inner - 1e-6).all() and (r <= outer + 1e-6).all()
    apart = np.linalg.norm(centres[:, None] - centres[None], axis=-1) + 9 * np.eye(20)
    assert apart.min() >= 2 * params.r_obstacle + params.obstacle_gap - 1e-6
    assert (np.linalg.norm(centres - [2.04, 0.0], axis=-1)
            >= params.r_prey + params.r_obstacle + params.obstacle_gap - 1e-6).all()
    assert (np.abs(centres).max(-1) <= params.arena_size - params.r_obstacle
            - params.obstacle_gap + 1e-6).all()
    np.testing.assert_array_equal(centres, field_of(seed, params=params)[0])
  assert not np.array_equal(field_of(0)[0], field_of(1)[0])


@pytest.mark.slow
def test_robots_start_where_they_would_without_obstacles():
  from swarmjax.sim.batch import compiled_segments
  poses = {}
  for k in (0, 20):
    m, begin, _, _ = compiled_segments(Setup(10, "moving", 1.8, n_obstacles=k), Params(),
                                       Physics(), 10)
    carry, failed = begin(m, jnp.arange(4, dtype=jnp.int32))
    poses[k] = np.asarray(carry.data.qpos)
    assert not np.asarray(failed).any()
  np.testing.assert_array_equal(poses[0], poses[20])


def test_a_crowded_field_and_walls_that_cut_the_start_or_the_prey_are_refused():
  with pytest.raises(ValueError, match="cover"):
    Setup(10, "moving", 1.8, n_obstacles=200).check(Params())
  with pytest.raises(ValueError, match="no room for obstacles"):
    Setup(10, "moving", n_obstacles=1).check(Params(obstacle_field=0.6))
  with pytest.raises(ValueError, match="start disc"):
    Setup(10, "moving").check(Params(arena="square", arena_size=0.5))
  with pytest.raises(ValueError, match="beyond the arena's walls"):
    Setup(10, "moving", 4.05).check(Params(arena="circle", arena_size=3.0))
  with pytest.raises(ValueError, match="arena must be one of"):
    Params(arena="hexagon")
  with pytest.raises(ValueError, match="n_obstacles must be an int"):
    Setup(10, "moving", n_obstacles=-1)
  Setup(10, "moving", 1.8, n_obstacles=40).check(Params())


@pytest.mark.slow
def test_an_explorer_whose_circle_round_the_nest_meets_an_obstacle_stops_short_of_it():
  # A lone forward explorer circles the nest (nothing else in sight); an obstacle on its circle
  # turns it away before it touches, and with nothing else to pull it on, the repulsion and the
  # circling cancel: it stays in front of the obstacle (the thesis's behaviours are written
  # for the empty plane; docs/model.md, "Walls and obstacles").
  setup, start = Setup(1, "static", n_obstacles=1), [[0.35, 0.0, 0.0]]
  angles = {}
  for where in ((-0.05, -0.33), (10.0, 0.0)):
    _, trace = run_scenario(setup, start, initial_controller(1), 300, p_expl_chain=1e-9,
                            obstacles=np.array([where]))
    xy = trace.pose[:, 0, :2]
    angles[where] = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
    clearance = np.linalg.norm(xy - where, axis=-1) - Params().r_obstacle - Params().r_sbot
    assert clearance.min() > 0 and trace.min_gap.min() > 0
  blocked, free = angles[(-0.05, -0.33)], angles[(10.0, 0.0)]
  assert free[-1] < -3 * np.pi  # without it, more than one and a half turns in 30 s
  assert blocked[-1] > -np.pi / 2 and np.ptp(blocked[-200:]) < 0.1  # with it, stopped


@pytest.mark.slow
def test_goal_search_among_obstacles_in_walls_runs_within_the_bound():
  params = Params(arena="square", arena_size=3.0)
  with_obstacles = run_batch(Setup(10, "moving", 1.8, n_obstacles=20), [0, 1], 0.1, 0.01, 300,
                             params=params)
  assert not with_obstacles.nan.any() and not with_obstacles.placement_failed.any()
  assert with_obstacles.max_penetration.max() < MAX_OVERLAP_M
