"""Physics choices justified: interpenetration stays under 5 mm when robots drive at full speed
into each other or into the nest, and the drive tracks the wheel command within a control step."""

import dataclasses
import functools
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from swarmjax.sim import mjx_stages, world
from swarmjax.sim.params import Params
from swarmjax.sim.physics import MAX_OVERLAP_M, Physics
from swarmjax.sim.setup import Setup

# MJX rollouts and their compiles: the quick subset (-m "not slow") leaves them out.
pytestmark = pytest.mark.slow

P, PH = Params(), Physics()
# mjx.step, as MJX ships it
MJX_OWN_STEP = dict(mass_matrix="recomputed", transmission="mjx", constraint="mjx")


@functools.lru_cache(maxsize=None)
def stepper(physics=PH, n_robots=3):
  _, mjx_model = world.build_model(Setup(n_robots, "static"), P, physics)
  step = jax.jit(lambda m, d, wheels: world.physics_step(m, d, wheels, P, physics))
  return mjx_model, step


def drive(pose, wheels, n_steps, physics=PH):
  """Holds constant wheel speeds; returns the final data and each control step's smallest gap."""
  mjx_model, step = stepper(physics, len(pose))
  data = world.initial_data(mjx_model, jnp.asarray(pose, jnp.float32))
  gaps = []
  for _ in range(n_steps):
    data, gap = step(mjx_model, data, jnp.asarray(wheels, jnp.float32))
    gaps.append(float(gap))
  return data, np.array(gaps)


def test_full_speed_collisions_stay_within_5mm():
  # Robots 0 and 1 head-on at full speed; robot 2 drives into the nest for 15 s.
  pose = [[0.3, 0.6, 0.0], [0.7, 0.6, np.pi], [0.5, 0.0, np.pi]]
  data, gaps = drive(pose, np.ones((3, 2)), 150)
  assert gaps.min() > -MAX_OVERLAP_M
  assert gaps[:5].min() > 0  # they started apart
  xy = np.asarray(world.pose(data))[:, :2]
  assert np.linalg.norm(xy[0] - xy[1]) > 2 * P.r_sbot - MAX_OVERLAP_M
  assert np.linalg.norm(xy[2]) > P.r_nest + P.r_sbot - MAX_OVERLAP_M


def test_the_default_solver_iterations_are_converged_at_the_default_speed():
  # With frictionless (condim 1) contacts the solver's cost is nearly quadratic where contacts act,
  # so two Newton steps with one line-search step land close to what 4 + 4 iterations reach:
  # after 6 s of three robots pushing into each other and the nest at the default v_max, within
  # 0.2 mm (a tenth of the reference comparison's tolerance). (At Table 3.3's 0.075 m/s one
  # iteration is.)
  pose = [[0.3, 0.6, 0.0], [0.7, 0.6, np.pi], [0.5, 0.0, np.pi]]
  wheels = np.array([[1.0, 1.0], [1.0, 0.8], [0.7, 1.0]])
  few, gaps_few = drive(pose, wheels, 60)
  four, gaps_four = drive(pose, wheels, 60, dataclasses.replace(PH, solver_iterations=4,
                                                                ls_iterations=4))
  assert gaps_few.min() < PH.contact_margin  # contacts acted (from a gap of the margin on)
  np.testing.assert_allclose(np.asarray(few.qpos), np.asarray(four.qpos), atol=2e-4)
  np.testing.assert_allclose(gaps_few, gaps_four, atol=2e-4)


def test_a_pileup_holds_the_bound_under_the_default_physics_and_the_first_grids():
  # Five robots in a line, 1 cm apart, drive at full speed into the nest: each contact is
  # pushed by those behind it. The first grid's physics (Physics.v1: MJX's own step, 5 substeps,
  # one Newton iteration, no margin) at its 0.075 m/s, and the default physics (4 substeps, two
  # iterations, 3 mm margin) at the default 0.15 m/s, keep the line within the bound (one
  # iteration at 0.15 m/s is not converged here).
  y0 = P.r_nest + P.r_sbot + 0.02
  pose = [[0.0, y0 + i * (2 * P.r_sbot + 0.01), -np.pi / 2] for i in range(5)]
  settings = {"v1": (np.full((5, 2), 0.5), Physics.v1()),
              "default": (np.ones((5, 2)), PH)}
  deepest = {name: drive(pose, wheels, 30, physics)[1].min()
             for name, (wheels, physics) in settings.items()}
  assert -MAX_OVERLAP_M < deepest["v1"] < 0
  assert -MAX_OVERLAP_M < deepest["default"] < 0


def test_a_head_on_meeting_at_full_speed_stays_within_the_bound_at_every_phase():
  # Two robots drive into each other at the default v_max: 7.5 mm closer every 25 ms substep, so
  # how deep they meet depends on the gap at their last substep apart; twelve start offsets
  # cover one substep's travel. Without a contact margin the worst phase passes the bound; the
  # default margin of 3 mm starts the push in time (4.35 mm measured; 2 mm give 4.98 mm, and
  # at 5 substeps of 20 ms, 2 mm give 3.66 mm).
  offsets = np.linspace(0, 0.0075, 12, endpoint=False)
  poses = [[[0.8 - o, 0.8, 0.0], [1.2, 0.8, np.pi]] for o in offsets]
  deepest = {margin: min(drive(pose, np.ones((2, 2)), 25,
                               dataclasses.replace(PH, contact_margin=margin))[1].min()
                         for pose in poses)
             for margin in (0.0, PH.contact_margin)}
  assert deepest[0.0] < -MAX_OVERLAP_M
  assert -MAX_OVERLAP_M < deepest[PH.contact_margin] < 0


def test_keeping_the_deepest_contacts_changes_nothing_while_they_cover_every_touch():
  # Three robots and the nest have 6 candidate pairs; the scene touches two at a time (0-1
  # head-on, 2 in the nest). The 2 deepest rows give the trajectory of all 6; 1 row does not.
  pose = [[0.3, 0.6, 0.0], [0.7, 0.6, np.pi], [0.5, 0.0, np.pi]]
  every, gaps_every = drive(pose, np.ones((3, 2)), 60)
  two, gaps_two = drive(pose, np.ones((3, 2)), 60,
                        Physics(max_contacts=2, contact_rows_rule="fixed"))
  one, _ = drive(pose, np.ones((3, 2)), 60, Physics(max_contacts=1, contact_rows_rule="fixed"))
  assert gaps_every.min() < PH.contact_margin  # contacts acted (from a gap of the margin on)
  np.testing.assert_allclose(np.asarray(two.qpos), np.asarray(every.qpos), atol=1e-5)
  np.testing.assert_allclose(gaps_two, gaps_every, atol=1e-5)
  assert np.abs(np.asarray(one.qpos) - np.asarray(every.qpos)).max() > 1e-3


def test_a_contact_margin_starts_the_push_before_the_bodies_touch():
  # Head-on at Table 3.3's 0.075 m/s (half the default v_max), one Newton iteration and 3
  # substeps, the robots close 5 mm a substep, so how deep they meet
  # depends on where the last substep before touching falls; eight start offsets cover it. A
  # margin of 2 mm makes the contact act from a 2 mm gap on: never deeper, and the deepest of
  # the eight shallower by most of the margin.
  three = dict(substeps=3, timestep=P.t_control / 3)
  deepest = {}
  for margin in (0.0, 0.002):
    gaps = []
    for offset in np.linspace(0, 0.005, 8, endpoint=False):
      pose = [[0.3 - offset, 0.6, 0.0], [0.7, 0.6, np.pi], [0.5 + offset, 0.0, np.pi]]
      gaps.append(drive(pose, np.full((3, 2), 0.5), 40,
                        Physics(**three, contact_margin=margin, solver_iterations=1))[1].min())
    deepest[margin] = np.array(gaps)
  assert deepest[0.0].min() < -0.004  # without it, the worst phase nearly meets the bound
  assert (deepest[0.002] >= deepest[0.0] - 1e-5).all()
  assert deepest[0.002].min() - deepest[0.0].min() > 0.0015


def test_contact_margin_is_refused_outside_its_range():
  with pytest.raises(ValueError, match="contact_margin"):
    Physics(contact_margin=-0.001)


def test_drive_tracks_the_command_without_side_slip():
  pose = [[0.0, 2.0, 0.3], [2.0, 0.0, 1.0], [-2.0, 0.0, 2.0]]
  wheels = np.array([[1.0, 1.0], [0.0, 1.0], [-1.0, 1.0]])
  data, _ = drive(pose, wheels, 2)
  qpos, qvel = np.asarray(data.qpos).reshape(3, 3), np.asarray(data.qvel).reshape(3, 3)
  heading = qpos[:, 2]
  forward = qvel[:, 0] * np.cos(heading) + qvel[:, 1] * np.sin(heading)
  lateral = -qvel[:, 0] * np.sin(heading) + qvel[:, 1] * np.cos(heading)
  want_forward = P.v_max * wheels.mean(1)
  want_yaw = P.v_max * (wheels[:, 1] - wheels[:, 0]) / P.wheel_separation
  np.testing.assert_allclose(forward, want_forward, atol=0.03 * P.v_max)
  np.testing.assert_allclose(qvel[:, 2], want_yaw, atol=0.03 * 1.5)
  assert np.abs(lateral).max() < 0.02 * P.v_max


def test_timestep_must_match_the_control_step():
  with pytest.raises(ValueError, match="t_control"):
    world.build_model(Setup(2, "static"), P, Physics(timestep=0.02, substeps=4))


@pytest.mark.parametrize("precision", ["default", "highest"])
def test_mjx_products_are_traced_at_the_configured_matmul_precision(precision):
  physics = Physics(matmul_precision=precision)
  setup = Setup(2, "static", None)
  _, m = world.build_model(setup, P, physics)
  d = world.initial_data(m, jnp.asarray([[0.5, 0.0, 0.0], [0.7, 0.0, 0.0]]))
  hlo = jax.jit(lambda m, d: world.physics_step(m, d, jnp.zeros((2, 2)), P, physics)
                ).lower(m, d).as_text()
  found = set(re.findall(r"precision = \[(\w+), (\w+)\]", hlo))
  assert found == {(precision.upper(), precision.upper())}


def test_unknown_matmul_precision_is_refused():
  with pytest.raises(ValueError, match="matmul_precision"):
    Physics(matmul_precision="tf32")


def test_unknown_mjx_impl_is_refused():
  with pytest.raises(ValueError, match="impl"):
    Physics(impl="cpp")


def test_the_constant_mass_matrix_is_what_mjx_computes_in_any_state():
  # The premise of Physics.mass_matrix="constant": in any pose and at any velocity MJX's forward
  # gives the matrix factored once at build time, and no bias or passive force (bias: float32
  # rounding of the rotations, 2e-8 N here, against drive forces up to 2 N).
  _, m = world.build_model(Setup(3, "static"), P, Physics(mass_matrix="constant"))
  rng = np.random.default_rng(0)
  d = world.initial_data(m, jnp.asarray(rng.uniform(-1, 1, (3, 3)) * [0.8, 0.8, 3], jnp.float32))
  d = jax.jit(world.mjx.forward)(m.model, d.replace(qvel=jnp.asarray(rng.normal(size=9),
                                                                      jnp.float32)))
  np.testing.assert_allclose(np.asarray(d._impl.M), np.asarray(m.rest._impl.M), rtol=1e-6)
  factor = np.asarray(m.rest._impl.qLD)
  np.testing.assert_allclose(factor.T @ factor, np.asarray(m.rest._impl.M), rtol=1e-6)
  assert np.abs(np.asarray(d.qfrc_bias)).max() < 1e-6
  assert np.abs(np.asarray(d.qfrc_passive)).max() == 0


def test_a_constant_mass_matrix_gives_the_recomputed_trajectory():
  # The collisions of the first test (head-on, into the nest) with the mass matrix factored once:
  # within float32 rounding of MJX's own step, contacts included.
  pose = [[0.3, 0.6, 0.0], [0.7, 0.6, np.pi], [0.5, 0.0, np.pi]]
  wheels = [[1.0, 1.0], [1.0, 0.8], [0.7, 1.0]]
  recomputed, gaps_recomputed = drive(pose, wheels, 60, Physics(**MJX_OWN_STEP))
  constant, gaps_constant = drive(pose, wheels, 60, Physics(mass_matrix="constant"))
  assert gaps_recomputed.min() < 0
  np.testing.assert_allclose(np.asarray(constant.qpos), np.asarray(recomputed.qpos), atol=1e-5)
  np.testing.assert_allclose(gaps_constant, gaps_recomputed, atol=1e-5)


def test_a_diagonal_mass_matrix_gives_the_recomputed_trajectory():
  # The same collisions with the diagonal matrix's step (division, Woodbury through the contact
  # rows, no damping refactorisation) and the closed-form transmission, at two Newton iterations
  # (the default step, compiled once for the other tests too) and one. The planar transmission
  # is MJX's own by the next test.
  pose = [[0.3, 0.6, 0.0], [0.7, 0.6, np.pi], [0.5, 0.0, np.pi]]
  wheels = [[1.0, 1.0], [1.0, 0.8], [0.7, 1.0]]
  for iterations in (2, 1):
    recomputed, gaps_recomputed = drive(pose, wheels, 60, Physics(solver_iterations=iterations,
                                                                  **MJX_OWN_STEP))
    diagonal, gaps_diagonal = drive(pose, wheels, 60, Physics(
        solver_iterations=iterations, mass_matrix="diagonal", transmission="planar"))
    assert gaps_recomputed.min() < 0
    np.testing.assert_allclose(np.asarray(diagonal.qpos), np.asarray(recomputed.qpos), atol=1e-5)
    np.testing.assert_allclose(gaps_diagonal, gaps_recomputed, atol=1e-5)


def test_the_planar_transmission_is_mjx_s():
  # Physics.transmission="planar" against MJX's site Jacobians, in random poses of three robots.
  _, m = world.build_model(Setup(3, "static"), P, Physics(mass_matrix="constant"))

  @jax.jit  # one compile, rather than dispatching MJX's kinematics op by op three times
  def both(pose):
    smooth = mjx_stages.smooth
    d = smooth.com_pos(m.model, smooth.kinematics(m.model, world.initial_data(m, pose)))
    return mjx_stages.planar_transmission(m.model, d), mjx_stages.smooth.transmission(m.model, d)

  rng = np.random.default_rng(1)
  for _ in range(3):
    ours, mjx_own = both(jnp.asarray(rng.uniform(-1, 1, (3, 3)) * [0.8, 0.8, 7], jnp.float32))
    np.testing.assert_allclose(np.asarray(ours._impl.actuator_moment),
                               np.asarray(mjx_own._impl.actuator_moment), atol=1e-6)
    np.testing.assert_allclose(np.asarray(ours.actuator_length),
                               np.asarray(mjx_own.actuator_length), atol=1e-6)


def test_the_planar_constraint_rows_are_mjx_s():
  # Physics.constraint="planar" against MJX's make_constraint, in crowded random poses of six
  # robots round the nest (every row, active or not), at random velocities.
  _, m = world.build_model(Setup(6, "static"), P, Physics(constraint="planar"))

  @jax.jit
  def both(pose, qvel):
    d = world.initial_data(m, pose).replace(qvel=qvel)
    d = mjx_stages.smooth.com_pos(m.model, mjx_stages.smooth.kinematics(m.model, d))
    d = mjx_stages.collision_driver.collision(m.model, d)
    return (mjx_stages.planar_constraint(m.model, d)._impl,
            mjx_stages.constraint.make_constraint(m.model, d)._impl)

  rng = np.random.default_rng(2)
  active = 0
  for _ in range(6):
    pose = np.concatenate([rng.uniform(-0.3, 0.3, (6, 2)), rng.uniform(-3, 3, (6, 1))], 1)
    ours, mjx_own = both(jnp.asarray(pose, jnp.float32),
                         jnp.asarray(rng.normal(0, 0.1, 18), jnp.float32))
    for field in ("efc_J", "efc_D", "efc_aref", "efc_pos", "efc_margin", "efc_frictionloss"):
      np.testing.assert_allclose(np.asarray(getattr(ours, field)),
                                 np.asarray(getattr(mjx_own, field)), rtol=1e-5, atol=1e-7)
    active += int(np.sum(np.asarray(mjx_own.efc_pos) < np.asarray(mjx_own.efc_margin)))
  assert active >= 6  # the poses touch: rows with forces were compared, not only idle ones


def test_the_planar_constraint_gives_mjx_s_trajectory():
  # The collisions of the first test under the default step (closed-form rows) and with MJX's
  # make_constraint.
  pose = [[0.3, 0.6, 0.0], [0.7, 0.6, np.pi], [0.5, 0.0, np.pi]]
  wheels = [[1.0, 1.0], [1.0, 0.8], [0.7, 1.0]]
  assert Physics().constraint == "planar"
  rows, gaps_rows = drive(pose, wheels, 60, Physics(constraint="mjx"))
  planar, gaps_planar = drive(pose, wheels, 60)
  assert gaps_rows.min() < 0
  np.testing.assert_allclose(np.asarray(planar.qpos), np.asarray(rows.qpos), atol=1e-5)
  np.testing.assert_allclose(gaps_planar, gaps_rows, atol=1e-5)


def test_the_planar_constraint_is_refused_where_it_would_be_wrong():
  with pytest.raises(ValueError, match="constraint must be one of"):
    Physics(constraint="sparse")
  with pytest.raises(ValueError, match="needs constraint='mjx'"):
    Physics(**{**MJX_OWN_STEP, "constraint": "planar"})
  robot = ('<mujoco><worldbody><body><joint type="slide" axis="1 0 0"{}/><joint type="slide" '
           'axis="0 1 0"/><joint type="hinge" axis="0 0 1"/><geom type="sphere" size="0.05" '
           'condim="1" pos="{}"/></body></worldbody></mujoco>')
  mjx_stages.check_planar_constraint(
      world.mujoco.MjModel.from_xml_string(robot.format("", "0 0 0")))
  limited = robot.format(' limited="true" range="-1 1"', "0 0 0")
  off_centre = robot.format("", "0.02 0 0")  # its centre of mass off the hinge axis
  for xml in (limited, off_centre):
    with pytest.raises(ValueError, match="constraint='planar' needs"):
      mjx_stages.check_planar_constraint(world.mujoco.MjModel.from_xml_string(xml))


def test_the_unrolled_cholesky_solve_solves():
  rng = np.random.default_rng(3)
  for n in (1, 3, 8):
    a = rng.normal(size=(n, n))
    s = np.eye(n) + a @ a.T * rng.uniform(0, 50)
    b = rng.normal(size=n)
    solved = mjx_stages._cholesky_solve(jnp.asarray(s), jnp.asarray(b))
    np.testing.assert_allclose(np.asarray(solved), np.linalg.solve(s, b), rtol=1e-4, atol=1e-5)


def test_a_mass_matrix_that_is_not_diagonal_is_refused():
  base = ('<mujoco><worldbody><body><joint type="slide" axis="1 0 0"/><joint type="hinge" '
          'axis="0 0 1"{}/><geom type="sphere" size="0.05" pos="{}"/></body></worldbody>'
          '</mujoco>')
  mjx_stages.check_diagonal_mass(world.mujoco.MjModel.from_xml_string(base.format("", "0 0 0")))
  off_axis = world.mujoco.MjModel.from_xml_string(base.format("", "0 0.1 0"))
  damped = world.mujoco.MjModel.from_xml_string(base.format(' damping="0.1"', "0 0 0"))
  for model in (off_axis, damped):
    with pytest.raises(ValueError, match="diagonal mass matrix and no joint damping"):
      mjx_stages.check_diagonal_mass(model)


def test_mass_matrix_is_refused_unless_known_and_under_mjx_jax():
  with pytest.raises(ValueError, match="mass_matrix must be one of"):
    Physics(mass_matrix="sparse")
  with pytest.raises(ValueError, match="impl='warp' runs its own step"):
    Physics(impl="warp")
  Physics(impl="warp", **MJX_OWN_STEP)
  with pytest.raises(ValueError, match="needs integrator='Euler'"):
    Physics(mass_matrix="diagonal", integrator="implicitfast")
  with pytest.raises(ValueError, match=r"needs max_contacts in \[1, 16\]"):
    Physics(mass_matrix="diagonal", max_contacts=0)
  with pytest.raises(ValueError, match="needs solver='Newton'"):
    Physics(mass_matrix="diagonal", solver="CG")
  with pytest.raises(ValueError, match="transmission must be one of"):
    Physics(mass_matrix="diagonal", transmission="tendon")
  with pytest.raises(ValueError, match="needs transmission='mjx'"):
    Physics(mass_matrix="recomputed")


def _pushed_pairs_gap(physics, trials=4, steps=30):
  """Smallest gap per trial of ``trials`` pairs of robots driven into each other."""
  _, m = world.build_model(Setup(2, "static"), P, physics)
  pose = jnp.asarray([[[0.5 + 0.3 * b, 0.0, 0.0], [0.625 + 0.3 * b, 0.0, np.pi]]
                      for b in range(trials)], jnp.float32)

  def run(p):
    body = lambda d, _: world.physics_step(m, d, jnp.ones((2, 2)), P, physics)  # noqa: E731
    return jax.lax.scan(body, world.initial_data(m, p), None, length=steps)[1].min()

  return np.asarray(jax.jit(jax.vmap(run))(pose))


def test_warp_matches_jax_with_a_pool_for_the_batch_and_drops_contacts_without():
  pytest.importorskip("warp")  # the optional `warp` extra (benchmarks/device/fetch_warp.sh)
  jax_gaps = _pushed_pairs_gap(Physics(max_contacts=1))
  assert (jax_gaps > -MAX_OVERLAP_M).all()
  np.testing.assert_allclose(_pushed_pairs_gap(Physics(impl="warp", max_contacts=1,
                                                       warp_contact_pool=4, **MJX_OWN_STEP)),
                             jax_gaps, atol=1e-5)
  starved = _pushed_pairs_gap(Physics(impl="warp", max_contacts=1, warp_contact_pool=1,
                                      **MJX_OWN_STEP))
  assert (starved < -0.05).sum() == 3  # one pool slot for four touching pairs


def test_the_prey_distance_spans_the_rims_or_the_centres():
  # The 180 cm label: 3 aligned members' reach from the nest's rim to the prey's rim, or the
  # same distance between the centres, r_nest + r_prey nearer; a centre inside reach is refused.
  d = P.prey_distance(3)
  assert world.prey_position(Setup(10, "static", d), P)[0] == pytest.approx(P.r_nest + d + P.r_prey)
  centres = dataclasses.replace(P, prey_distance_between="centres")
  assert world.prey_position(Setup(10, "static", d), centres)[0] == pytest.approx(d)
  with pytest.raises(ValueError, match="overlaps the nest"):
    Setup(10, "static", 0.2).check(centres)
  with pytest.raises(ValueError, match="prey_distance_between"):
    dataclasses.replace(P, prey_distance_between="edges")


def _random_pose(n, seed=0, cover=0.3, gap=5e-4):
  """A random non-overlapping pose of ``n`` robots round the nest (pairs at least ``gap`` apart,
  a disc that they cover by ``cover``), so that some pairs start inside the contact margin, and
  random wheel speeds."""
  rng = np.random.default_rng(seed)
  radius = np.sqrt(n * P.r_sbot**2 / cover + (P.r_nest + P.r_sbot)**2)
  centres = []
  while len(centres) < n:
    c = rng.uniform(-radius, radius, 2)
    if (np.linalg.norm(c) <= radius and np.linalg.norm(c) >= P.r_nest + P.r_sbot + gap
        and all(np.linalg.norm(c - o) >= 2 * P.r_sbot + gap for o in centres)):
      centres.append(c)
  pose = np.concatenate([np.array(centres), rng.uniform(-np.pi, np.pi, (n, 1))], 1)
  return pose.astype(np.float32), rng.uniform(-1, 1, (n, 2)).astype(np.float32)


# MuJoCo and MJX store the mass matrix sparse from nv = 60 (20 robots) under opt.jacobian "auto"
# (mjx's support.is_sparse); build_mjcf sets "dense" so that the closed-form stages read it at
# every size. 19 and 20 robots straddle that threshold, 70 lies well past it.
@pytest.mark.parametrize("n_robots", [19, 20, 70])
def test_the_default_step_is_mjx_s_own_on_both_sides_of_the_sparse_threshold(n_robots):
  model, fast = world.build_model(Setup(n_robots, "static"), P, PH)
  _, own = world.build_model(Setup(n_robots, "static"), P, Physics(**MJX_OWN_STEP))
  assert model.nv == 3 * n_robots and model.opt.jacobian == world.mujoco.mjtJacobian.mjJAC_DENSE
  assert fast.rest._impl.M.shape == own.rest._impl.M.shape == (model.nv, model.nv)
  pose, wheels = _random_pose(n_robots)

  @jax.jit  # one compile for both steps: cheaper than two
  def both(fast, own, pose, wheels):
    return [world.physics_step(m, world.initial_data(m, pose), wheels, P, physics)
            for m, physics in ((fast, PH), (own, Physics(**MJX_OWN_STEP)))]

  (ours, gap_ours), (mjx_own, gap_own) = both(fast, own, pose, wheels)
  assert float(gap_own) < PH.contact_margin  # contact rows acted during the substeps
  np.testing.assert_allclose(np.asarray(ours.qpos), np.asarray(mjx_own.qpos), atol=1e-6)
  np.testing.assert_allclose(np.asarray(ours.qvel), np.asarray(mjx_own.qvel), atol=1e-5)
  np.testing.assert_allclose(float(gap_ours), float(gap_own), atol=1e-6)


def test_a_sparse_layout_falls_back_to_mjx_s_own_step(monkeypatch, capsys):
  # Were MJX to store the mass matrix sparse (the "auto" rule from 20 robots, or a TPU), the fast
  # stages could not read it: build_model says so in one line and the substep is mjx.step.
  mjcf = world.build_mjcf
  monkeypatch.setattr(world, "build_mjcf", lambda *a: mjcf(*a).replace('jacobian="dense"',
                                                                       'jacobian="sparse"'))
  model, m = world.build_model(Setup(2, "static"), P, PH)
  lines = capsys.readouterr().out.strip().splitlines()
  assert len(lines) == 1 and "running MJX's own step" in lines[0] and "nv = 6" in lines[0]
  assert not mjx_stages.dense_layout(model) and not mjx_stages.dense_layout(m.model)
  assert m.rest._impl.M.shape == (model.nC,)  # MJX's own sparse data, no dense matrix written
  assert mjx_stages.substep_function(PH, m.model) is mjx_stages.mjx.step
  assert mjx_stages.substep_function(PH) is not mjx_stages.mjx.step
  assert world.mujoco.MjModel.from_xml_string(mjcf(Setup(20, "static"), P, PH)).opt.jacobian == (
      world.mujoco.mjtJacobian.mjJAC_DENSE)


def test_the_mass_matrix_is_read_without_colliding_the_robots_at_rest():
  # At qpos0 every robot sits at the origin: mj_forward would collide every pair (5,050 contacts
  # for 100 robots) and overflow MuJoCo's arena. The matrix alone is mj_forward's, bit for bit.
  def mjcf_model(n):
    return world.mujoco.MjModel.from_xml_string(world.build_mjcf(Setup(n, "static"), P, PH))

  model = mjcf_model(10)
  data = world.mujoco.MjData(model)
  world.mujoco.mj_forward(model, data)
  full = np.zeros((model.nv, model.nv))
  world.mujoco.mj_fullM(model, data, full)
  np.testing.assert_array_equal(mjx_stages.mass_matrix(model), full)
  big = mjcf_model(100)
  mjx_stages.check_diagonal_mass(big)
  np.testing.assert_array_equal(np.diag(mjx_stages.mass_matrix(big))[:3], np.diag(full)[:3])


def test_contact_rows_follow_half_the_robots_past_max_contacts():
  assert [PH.contact_rows(n) for n in (1, 10, 16, 17, 40, 80, 200)] == [8, 8, 8, 9, 20, 40, 100]
  fixed = Physics(contact_rows_rule="fixed")
  every = Physics(max_contacts=0, mass_matrix="recomputed", transmission="mjx", constraint="mjx")
  assert fixed.contact_rows(80) == 8 and every.contact_rows(80) == 0
  with pytest.raises(ValueError, match="contact_rows_rule must be one of"):
    Physics(contact_rows_rule="all")


def test_a_crowd_of_40_keeps_a_row_per_touch_and_stays_shallower():
  # 40 robots start crowded round the nest: up to 20 pairs touch at once in the first seconds.
  # With 8 rows the deepest overlap of these eight trials is 4.9 mm (within a hair of the 5 mm
  # bound); with the default row per two robots (20) it stays under half the bound.
  import swarmjax as sj
  deepest = {rule: sj.run_batch(Setup(40, "moving"), list(range(8)), 0.01, 0.001, 150,
                                physics=Physics(contact_rows_rule=rule)).max_penetration.max()
             for rule in ("fixed", "half_the_robots")}
  assert deepest["half_the_robots"] < MAX_OVERLAP_M / 2 < deepest["fixed"]


def test_two_rings_driven_into_the_nest_need_a_row_per_touch():
  # Nine robots round the nest and nine behind them drive at it at full speed: some 27 pairs
  # touch at once. Too few rows let bodies into each other (the rows keep only the deepest).
  pose = []
  for ring, radius in enumerate((P.r_nest + P.r_sbot + 0.03, P.r_nest + 3 * P.r_sbot + 0.05)):
    for i in range(9):
      a = 2 * np.pi * (i + 0.5 * ring) / 9
      pose.append([radius * np.cos(a), radius * np.sin(a), a + np.pi])
  deepest = [-drive(pose, np.ones((18, 2)), 40, physics)[1].min() for physics in (
      Physics(contact_rows_rule="fixed"), Physics(max_contacts=16),
      Physics(mass_matrix="constant", max_contacts=24))]
  assert deepest[0] > 3 * MAX_OVERLAP_M and deepest[1] < deepest[0] / 3
  assert deepest[2] < MAX_OVERLAP_M / 2
