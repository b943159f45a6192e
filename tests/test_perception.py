"""Camera (occlusion, distance, bearing, range, noise), proximity, and the trial's metrics on
hand-built geometry."""

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scenes import member, swarm

from swarmjax.sim import fused_camera, metrics
from swarmjax.sim.codes import N_COLOURS, Colour, State
from swarmjax.sim.params import Params
from swarmjax.sim.perception import Scene, add_camera_noise, camera, proximity
from swarmjax.sim.physics import Physics
from swarmjax.sim.setup import Setup
from swarmjax.sim.trial import World, make_scene, observe

P = Params()
R_S = P.r_sbot


def scene(robots, nest=(0.0, 0.0), prey=None, colours=None):
  """Scene of robots at (x, y) positions (LEDs off unless ``colours``), a nest and a prey."""
  n = len(robots)
  centre = np.array(list(robots) + [nest, prey if prey is not None else (1e6, 1e6)], np.float32)
  colour = list(colours or [Colour.EXPLORER] * n) + [Colour.NEST, Colour.PREY]
  return Scene(centre=jnp.asarray(centre),
               radius=jnp.asarray([R_S] * n + [P.r_nest, P.r_prey], jnp.float32),
               colour=jnp.asarray(colour, jnp.int32),
               present=jnp.asarray([True] * (n + 1) + [prey is not None]))


def look(sc, index=0, heading=0.0):
  pose = jnp.array([*np.asarray(sc.centre[index]), heading], jnp.float32)
  return jax.tree_util.tree_map(np.asarray, camera(index, pose, sc, P))


def test_distance_is_to_the_perimeter_and_bearing_relative_to_heading():
  sc = scene([(0.0, 0.5)], nest=(0.0, 0.0))
  seen = look(sc, heading=0.0)
  nest = 1
  assert seen.seen[nest]
  assert abs(seen.dist[nest] - (0.5 - P.r_nest)) < 1e-3
  assert abs(seen.bearing[nest] - (-np.pi / 2)) < 1e-3
  turned = look(sc, heading=-np.pi / 2)
  assert abs(turned.bearing[nest]) < 1e-3


def test_occlusion_hides_a_robot_behind_another():
  hidden = look(scene([(0.0, 0.0), (0.2, 0.0), (0.4, 0.0)], nest=(-3.0, 0.0)))
  assert hidden.seen[1] and not hidden.seen[2]
  visible = look(scene([(0.0, 0.0), (0.2, 0.0), (0.35, 0.25)], nest=(-3.0, 0.0)))
  assert visible.seen[1] and visible.seen[2]


def test_nothing_beyond_camera_range():
  near = look(scene([(0.0, 0.0), (P.d_camera + R_S - 0.01, 0.0)], nest=(-3.0, 0.0)))
  far = look(scene([(0.0, 0.0), (P.d_camera + R_S + 0.01, 0.0)], nest=(-3.0, 0.0)))
  assert near.seen[1] and not far.seen[1]
  assert not near.seen[0]  # never itself
  assert not near.seen[3]  # absent prey


def test_camera_noise_levels():
  truth = camera(0, jnp.zeros(3), scene([(0.0, 0.0), (0.3, 0.0), (-0.2, 0.2)]), P)
  palette = jnp.asarray(np.isin(np.arange(N_COLOURS), [1, 2, 3, 4, 5]))
  key = jax.random.key(0)
  quiet = add_camera_noise(key, truth, palette, P.noise_free())
  np.testing.assert_array_equal(quiet.dist, truth.dist)
  np.testing.assert_array_equal(quiet.colour, truth.colour)
  always = add_camera_noise(key, truth, palette, dataclasses.replace(P, camera_colour_noise=1.0))
  seen = np.asarray(truth.seen)
  flipped = np.asarray(always.colour)[seen]
  assert np.all(flipped != np.asarray(truth.colour)[seen]) and np.all(np.asarray(palette)[flipped])
  noisy = jax.vmap(lambda k: add_camera_noise(k, truth, palette, P).dist)(
      jax.random.split(key, 2000))
  rel = np.asarray(noisy)[:, 1] / float(truth.dist[1]) - 1
  assert abs(rel.std() - P.camera_distance_noise) < 0.003


@pytest.mark.parametrize("gap, want", [(0.0, 1.0), (0.05, 0.5), (0.12, 0.0)])
def test_proximity_activation_falls_linearly_with_the_gap(gap, want):
  sc = scene([(0.0, 0.0), (2 * R_S + gap, 0.0)], nest=(-3.0, 0.0))
  activation = np.asarray(proximity(0, jnp.zeros(3), sc, P))
  assert abs(activation[0] - want) < 1e-4
  assert np.all(activation[4:13] == 0)  # nothing to the left, behind or right


def chain_world(prey_distance):
  """Nest, then blue, green, red spaced d_chain along +x, and a prey ``prey_distance`` away."""
  setup = Setup(4, "static", prey_distance=prey_distance)
  w = World(setup, P, Physics())
  step = P.d_chain + R_S
  xs = [P.r_nest + P.d_chain + k * step for k in range(3)]
  pose = jnp.array([[x, 0.0, 0.0] for x in xs] + [[0.3, -0.6, 0.0]], jnp.float32)
  ctrl = swarm(member(Colour.BLUE, State.CHAIN_NOT_LAST),
               member(Colour.GREEN, State.CHAIN_NOT_LAST), member(Colour.RED),
               member(Colour.NONE, State.FORWARD_EXPLORER))
  truth = observe(pose, make_scene(pose, ctrl, w), w)
  return ctrl, truth, pose


def test_chain_of_three_connects_and_reaches_prey_at_the_formula_distance():
  d_prey = P.prey_distance(3)
  ctrl, truth, pose = chain_world(d_prey - 0.01)
  np.testing.assert_array_equal(metrics.connected_members(ctrl, truth), [True, True, True, False])
  np.testing.assert_array_equal(metrics.chain_depth(ctrl, truth), [1, 2, 3, 0])
  assert metrics.n_chains(ctrl, truth) == 1
  assert bool(metrics.goal_reached(ctrl, truth))
  assert abs(metrics.max_distance(ctrl, truth, pose[:, :2], jnp.zeros(2)) - pose[2, 0]) < 1e-6
  _, truth_far, _ = chain_world(d_prey + 0.02)
  assert not bool(metrics.goal_reached(ctrl, truth_far))


def test_broken_link_disconnects_the_tail():
  ctrl, truth, pose = chain_world(P.prey_distance(3) - 0.01)
  broken = dataclasses.replace(ctrl, positioned=jnp.array([True, False, True, False]))
  np.testing.assert_array_equal(metrics.connected_members(broken, truth), [True, False, False,
                                                                           False])
  assert not bool(metrics.goal_reached(broken, truth))


def crowded_scenes(n_scenes=24, n_robots=8, seed=0):
  """Random scenes of ``n_robots`` within 0.6 m of the nest (bodies may touch), the prey
  present in half of them, random LED colours; and each robot's pose."""
  rng = np.random.default_rng(seed)
  xy = rng.uniform(-0.6, 0.6, (n_scenes, n_robots, 2)).astype(np.float32)
  heading = rng.uniform(-8, 8, (n_scenes, n_robots, 1)).astype(np.float32)
  prey = np.where(np.arange(n_scenes)[:, None] % 2 == 0, [[0.5, 0.45]], [[1e6, 1e6]])
  centre = np.concatenate([xy, np.zeros((n_scenes, 1, 2)), prey[:, None]], 1).astype(np.float32)
  colour = np.concatenate([rng.integers(1, 5, (n_scenes, n_robots)),
                           np.tile([Colour.NEST, Colour.PREY], (n_scenes, 1))], 1)
  present = np.concatenate([np.ones((n_scenes, n_robots + 1), bool),
                            (np.arange(n_scenes) % 2 == 0)[:, None]], 1)
  radius = np.tile(np.array([R_S] * n_robots + [P.r_nest, P.r_prey], np.float32), (n_scenes, 1))
  scenes = Scene(centre=jnp.asarray(centre), radius=jnp.asarray(radius),
                 colour=jnp.asarray(colour, jnp.int32), present=jnp.asarray(present))
  return scenes, jnp.asarray(np.concatenate([xy, heading], -1))


def every_camera(cam):
  """``cam`` of every robot of every scene: Objects of (scenes, robots, objects) arrays."""
  def one_scene(scene, pose):
    return jax.vmap(cam, in_axes=(0, 0, None, None))(jnp.arange(pose.shape[0]), pose, scene, P)
  return jax.tree_util.tree_map(np.asarray, jax.jit(jax.vmap(one_scene))(*crowded_scenes()))


def test_fused_camera_sees_what_the_camera_sees():
  # Physics.camera="fused" (interpreted here): the same objects seen, in the same colours, at
  # the same distances up to float32 rounding and the same bearings, in crowded random scenes;
  # and skipping the objects out of range changes nothing at all.
  # The objects turned into the robot's frame (observer_frame) round otherwise, as closely.
  want = every_camera(camera)
  got = every_camera(fused_camera.camera)
  every = every_camera(functools.partial(fused_camera.camera, cull=False))
  turned = every_camera(functools.partial(fused_camera.camera, observer_frame=True))
  assert want.seen.sum() > 300 and (~want.seen).sum() > 300  # occlusion and range both at work
  for fused in (got, turned):
    np.testing.assert_array_equal(fused.seen, want.seen)
    np.testing.assert_array_equal(fused.colour, want.colour)
    np.testing.assert_allclose(fused.dist[want.seen], want.dist[want.seen], rtol=0, atol=1e-5)
    assert np.all(np.isinf(fused.dist[~want.seen]))
    np.testing.assert_allclose(fused.bearing, want.bearing, rtol=0, atol=1e-5)
  for field in ("seen", "dist", "bearing", "colour"):
    np.testing.assert_array_equal(getattr(got, field), getattr(every, field))


def test_fused_camera_skips_only_objects_no_ray_can_return():
  sc = scene([(0.0, 0.0), (0.3, 0.0), (P.d_camera + R_S + 0.01, 0.3)], nest=(-3.0, 0.0))
  pose = jnp.array([0.0, 0.0, 0.3], jnp.float32)
  keep = np.asarray(fused_camera.object_table(0, pose, sc, P))[fused_camera.KEEP, :5]
  np.testing.assert_array_equal(keep, [0, 1, 0, 0, 0])  # itself, in range, beyond, nest, prey
  fused = jax.tree_util.tree_map(np.asarray, fused_camera.camera(0, pose, sc, P))
  np.testing.assert_array_equal(fused.seen, look(sc, heading=0.3).seen)


def test_fused_camera_lowers_through_triton_for_the_gpu():
  # Pallas' Triton lowering runs without a GPU: every op of the kernel (its loops, the skip)
  # must have a Triton rule, else the GPU would refuse it at its first call.
  text = fused_camera.gpu_lowering_text(4, P)
  assert text.count("__gpu$xla.gpu.triton") == 1
  walled = fused_camera.gpu_lowering_text(4, P, n_walls=4)  # the walls' distances start the walk
  assert walled.count("__gpu$xla.gpu.triton") == 1 and walled != text


def test_physics_camera_threads_reach_the_fused_kernel():
  # Physics.camera_threads is Triton's warps a program times 32, the same outputs at any count
  # (interpreted here it changes nothing); the GPU lowering carries it.
  from swarmjax.sim.trial import CAMERA_FUNCTIONS
  assert CAMERA_FUNCTIONS["fused"](Physics(camera_threads=32)).keywords == {"num_warps": 1}
  assert "num_warps = 1 : i32" in fused_camera.gpu_lowering_text(4, P, num_warps=1)
  assert Physics().camera_threads == 128
  with pytest.raises(ValueError, match="camera_threads must be one of"):
    Physics(camera_threads=48)


def test_physics_camera_chooses_observe_s_camera():
  setup = Setup(4, "static")
  pose = jnp.array([[0.3, 0.0, 0.1], [0.6, 0.1, 2.0], [0.2, 0.4, -1.0], [-0.3, -0.2, 0.5]])
  ctrl = swarm(member(Colour.BLUE), member(Colour.GREEN), member(Colour.NONE),
               member(Colour.NONE, State.FORWARD_EXPLORER))
  views = [jax.tree_util.tree_map(np.asarray, observe(pose, make_scene(pose, ctrl, w), w))
           for w in (World(setup, P, Physics(camera=c)) for c in ("xla", "fused", "auto"))]
  np.testing.assert_array_equal(views[0].seen, views[1].seen)
  np.testing.assert_allclose(views[0].bearing, views[1].bearing, atol=1e-5)
  # The default, "auto": the fused kernel where Triton compiles it, XLA's passes elsewhere.
  assert Physics().camera == "auto"
  assert [Physics().resolved_camera(b) for b in ("gpu", "cpu", "tpu")] == ["fused", "xla", "xla"]
  assert Physics(camera="fused").resolved_camera("cpu") == "fused"
  here = views[1] if jax.default_backend() == "gpu" else views[0]
  jax.tree_util.tree_map(np.testing.assert_array_equal, views[2], here)
  with pytest.raises(ValueError, match="camera must be one of"):
    Physics(camera="raster")
