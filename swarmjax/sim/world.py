"""The physical world: an MJCF scene per setup, its MJX model, actuation and physics steps.

Each robot is a body with three joints (slide x, slide y, hinge z), so that ``qpos`` holds
``(x, y, heading)`` per robot and ``qpos.reshape(n, 3)`` is the swarm's pose. Collision
geometry is a sphere of the body radius at one common height: in planar motion that is exactly
the contact of two vertical cylinders, and sphere-sphere is an analytic pair in MJX. Nest and prey
are static world geoms. There is no gravity and no floor: the robots move in the plane and
only touch each other, the nest and the prey.

Differential drive goes through three velocity servos on a site at the robot's centre, expressed
in the robot's frame: forward speed and yaw rate follow the wheel command, and a lateral servo
holds the sideways speed at zero. Each has a force limit, so a robot pushed hard enough by a
contact yields.
"""

import contextlib
import dataclasses
import io
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from swarmjax.sim import arena
from swarmjax.sim.mjx_stages import (
  check_diagonal_mass,
  check_planar_constraint,
  dense_layout,
  substep_function,
  with_mass_matrix,
)
from swarmjax.sim.params import Params
from swarmjax.sim.physics import Physics
from swarmjax.sim.setup import Setup

with contextlib.redirect_stdout(io.StringIO()):  # MJX prints when the optional Warp is absent
  import mujoco
  from mujoco import mjx


OBSTACLE_PARKING = 1e3  # m: where the scene holds its obstacles until a trial places them


def nest_position() -> np.ndarray:
  """The nest sits at the origin."""
  return np.zeros(2)


def prey_position(setup: Setup, params: Params) -> np.ndarray:
  """Centre of the prey (``Setup.prey_centre``; NaN when the setup has none)."""
  centre = setup.prey_centre(params)
  return np.full(2, np.nan) if centre is None else np.array(centre)


def build_mjcf(setup: Setup, params: Params, physics: Physics) -> str:
  """MJCF text of the scene: nest, optional prey, the obstacles and walls
  (swarmjax.sim.arena), ``setup.n_robots`` differential-drive robots."""
  z = params.body_height / 2
  r = params.r_sbot
  m = params.robot_mass
  inertia_z = 0.5 * m * r**2  # solid cylinder about its axis
  inertia_xy = m * (3 * r**2 + params.body_height**2) / 12
  solref = " ".join(str(v) for v in physics.contact_solref)
  solimp = " ".join(str(v) for v in physics.contact_solimp)
  static = [f'<geom name="nest" type="sphere" size="{params.r_nest}" pos="0 0 {z}"/>',
            f'<geom name="nest_visual" type="cylinder" size="{params.r_nest} {z}" pos="0 0 {z}"'
            ' contype="0" conaffinity="0" rgba="1 0.85 0 1"/>']
  if setup.has_prey:
    px, py = prey_position(setup, params)
    static.append(f'<geom name="prey" type="sphere" size="{params.r_prey}" pos="{px} {py} {z}"/>')
    static.append(f'<geom name="prey_visual" type="cylinder" size="{params.r_prey} {z}" '
                  f'pos="{px} {py} {z}" contype="0" conaffinity="0" rgba="1 0 1 1"/>')
  for i in range(setup.n_obstacles):  # parked far apart; a trial moves them (with_obstacles)
    static.append(f'<geom name="obstacle{i}" type="sphere" size="{params.r_obstacle}" '
                  f'pos="{OBSTACLE_PARKING + 10 * i} 0 {z}"/>')
  for j, (nx, ny, offset) in enumerate(arena.walls(params)):  # each plane's normal points in
    static.append(f'<geom name="wall{j}" type="plane" size="0 0 1" '
                  f'pos="{offset * nx} {offset * ny} {z}" zaxis="{-nx} {-ny} 0"/>')
  bodies, actuators = [], []
  for i in range(setup.n_robots):
    bodies.append(f"""
    <body name="robot{i}" pos="0 0 {z}">
      <joint name="x{i}" type="slide" axis="1 0 0"/>
      <joint name="y{i}" type="slide" axis="0 1 0"/>
      <joint name="heading{i}" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{m}" diaginertia="{inertia_xy} {inertia_xy} {inertia_z}"/>
      <geom name="robot{i}" type="sphere" size="{r}"/>
      <geom type="cylinder" size="{r} {z}" contype="0" conaffinity="0" rgba=".9 .9 .9 1"/>
      <site name="drive{i}"/>
    </body>""")
    actuators.append(f"""
    <velocity site="drive{i}" gear="1 0 0 0 0 0" kv="{physics.kv_forward}" forcelimited="true"
      forcerange="{-physics.force_forward} {physics.force_forward}"/>
    <velocity site="drive{i}" gear="0 1 0 0 0 0" kv="{physics.kv_lateral}" forcelimited="true"
      forcerange="{-physics.force_lateral} {physics.force_lateral}"/>
    <velocity site="drive{i}" gear="0 0 0 0 0 1" kv="{physics.kv_yaw}" forcelimited="true"
      forcerange="{-physics.torque_yaw} {physics.torque_yaw}"/>""")
  rows = physics.contact_rows(setup.n_robots)
  custom = ("" if not rows else
            f'<custom><numeric name="max_contact_points" data="{rows}"/></custom>')
  return f"""<mujoco model="swarmjax-{setup.n_robots}">
  {custom}
  <option timestep="{physics.timestep}" gravity="0 0 0" integrator="{physics.integrator}"
    solver="{physics.solver}" iterations="{physics.solver_iterations}"
    ls_iterations="{physics.ls_iterations}" jacobian="dense">
    <!-- The dense layout (an nv x nv mass matrix) at every size: MuJoCo and MJX switch to the
         sparse one from nv = 60 (20 robots) under the default "auto", which the closed-form
         stages (swarmjax/sim/mjx_stages.py) do not read. -->
    <!-- No joint has damping, so Euler's implicit damping pass (a second factorisation of the
         mass matrix every step) would change nothing: skip it. -->
    <flag eulerdamp="disable"/>
  </option>
  <default><geom condim="1" solref="{solref}" solimp="{solimp}"
    margin="{physics.contact_margin / 2}"/></default>
  <worldbody>
    {''.join(static)}{''.join(bodies)}
  </worldbody>
  <actuator>{''.join(actuators)}
  </actuator>
</mujoco>"""


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class PhysicsModel:
  """The physics of one setup as the jitted programs take it: ``model`` the MJX model and
  ``rest`` its data at rest (every robot at the origin), both inputs rather than constants. The
  rest data is allocated once here because MuJoCo Warp can allocate it only from the MuJoCo
  model, outside any trace."""

  model: Any
  rest: Any


def build_model(setup: Setup, params: Params, physics: Physics):
  """The MuJoCo model of a setup and its ``PhysicsModel``. Under ``physics.impl == "warp"`` a trial
  has ``physics.contact_rows`` constraint rows (every candidate pair where 0; condim 1 gives one
  row a contact), and all the trials of one call share a pool of ``physics.warp_contact_pool``
  contacts (MuJoCo Warp sizes it once, for every world of a batch)."""
  physics.check(params)
  model = mujoco.MjModel.from_xml_string(build_mjcf(setup, params, physics))
  # A local device: under jax.distributed, jax.devices()[0] may belong to another process.
  device = jax.local_devices()[0]
  mjx_model = mjx.put_model(model, device=device, impl=physics.impl)
  sizes = {}
  if physics.impl == "warp":  # MuJoCo Warp prints when the single Newton iteration is used up
    mjx_model = mjx_model.replace(opt=mjx_model.opt.replace(
        _impl=mjx_model.opt._impl.replace(warn_overflow=0)))
    rows = physics.contact_rows(setup.n_robots) or len(contact_pairs(mjx_model))
    sizes = dict(naconmax=physics.warp_contact_pool, njmax=rows)
  rest = mjx.make_data(model, device=device, impl=physics.impl, **sizes)
  if physics.mass_matrix != "recomputed" and not dense_layout(model):
    # build_mjcf asks for the dense layout, so this is a safeguard, not a path taken today.
    print(f"swarmjax: MJX stores the mass matrix of {setup.n_robots} robots (nv = {model.nv}) "
          f"sparse, which Physics.mass_matrix={physics.mass_matrix!r} cannot read: running MJX's "
          "own step (mass_matrix='recomputed', transmission='mjx', constraint='mjx')", flush=True)
    return model, PhysicsModel(model=mjx_model, rest=rest)
  if physics.mass_matrix == "diagonal":
    check_diagonal_mass(model)
  if physics.constraint == "planar":
    check_planar_constraint(model)
  if physics.mass_matrix != "recomputed":
    rest = with_mass_matrix(model, rest)
  return model, PhysicsModel(model=mjx_model, rest=rest)



def contact_pairs(mjx_model) -> np.ndarray:
  """(pairs, 2) geom indices of the candidate contacts: every two collision geoms, less the
  pairs of static (world) geoms; a wall (plane) comes first in its pairs."""
  geoms = np.nonzero(np.asarray(mjx_model.geom_contype))[0]
  body = np.asarray(mjx_model.geom_bodyid)
  plane = np.asarray(mjx_model.geom_type) == mujoco.mjtGeom.mjGEOM_PLANE
  pairs = np.array([(b, a) if plane[b] else (a, b) for i, a in enumerate(geoms)
                    for b in geoms[i + 1:] if body[a] or body[b]], np.int32)
  return pairs.reshape(-1, 2)


def _geom_names(mjx_model) -> list:
  names = mjx_model.names
  return [names[adr:names.index(b"\0", adr)] for adr in np.asarray(mjx_model.name_geomadr)]


def obstacle_geoms(mjx_model) -> np.ndarray:
  """Geom indices of the obstacles (``build_mjcf``'s ``obstacle{i}``, in order)."""
  return np.asarray([i for i, name in enumerate(_geom_names(mjx_model))
                     if name.startswith(b"obstacle")], np.int32)


def geom_named(mjx_model, name: bytes) -> int:
  """The index of the geom called ``name``."""
  return _geom_names(mjx_model).index(name)


def with_obstacles(mjx_model: PhysicsModel, centres, prey=None) -> PhysicsModel:
  """``mjx_model`` with its obstacles at ``centres`` (n_obstacles, 2), one trial's field, and
  where ``prey`` (2,) is given its prey there (the obstacles and the prey are static geoms of the
  world, so their place is the model's)."""
  m = mjx_model.model
  ids = obstacle_geoms(m)
  pos = m.geom_pos
  if ids.size:
    pos = pos.at[ids, :2].set(centres.astype(pos.dtype))
  if prey is not None:
    pos = pos.at[geom_named(m, b"prey"), :2].set(prey.astype(pos.dtype))
  if pos is m.geom_pos:
    return mjx_model
  return dataclasses.replace(mjx_model, model=m.replace(geom_pos=pos))


def initial_data(mjx_model: PhysicsModel, pose: jax.Array):
  """MJX data at rest with the robots at ``pose`` (n, 3) = (x, y, heading)."""
  return mjx_model.rest.replace(qpos=pose.reshape(-1).astype(mjx_model.rest.qpos.dtype))


def pose(data) -> jax.Array:
  """(n, 3) array of (x, y, heading)."""
  return data.qpos.reshape(-1, 3)


def drive_command(wheels: jax.Array, params: Params) -> jax.Array:
  """Wheel speeds (n, 2) = (left, right) in [-1, 1] -> actuator targets (n * 3,).

  Forward speed ``v_max * (l + r) / 2``, yaw rate ``v_max * (r - l) / wheel_separation``,
  lateral speed 0.
  """
  left, right = wheels[:, 0], wheels[:, 1]
  forward = params.v_max * (left + right) / 2
  yaw = params.v_max * (right - left) / params.wheel_separation
  return jnp.stack([forward, jnp.zeros_like(forward), yaw], axis=-1).reshape(-1)


def physics_step(mjx_model: PhysicsModel, data, wheels: jax.Array, params: Params,
                 physics: Physics):
  """Advances one control step (``physics.substeps`` MJX steps) under constant wheel speeds.

  Returns the new data and the smallest signed distance between any two bodies seen at the
  substeps (negative: interpenetration), which is ``inf`` for a lone robot without nest contact
  candidates. MJX's products are traced at ``physics.matmul_precision``.
  """
  data = data.replace(ctrl=drive_command(wheels, params).astype(data.ctrl.dtype))

  pairs = contact_pairs(mjx_model.model)

  step = substep_function(physics, mjx_model.model)

  def substep(data, _):
    data = step(mjx_model.model, data)
    return data, _min_gap(mjx_model.model, data, pairs)

  with jax.default_matmul_precision(physics.matmul_precision):
    data, gaps = jax.lax.scan(substep, data, None, length=physics.substeps)
  return data, gaps.min()


def _min_gap(mjx_model, data, pairs: np.ndarray) -> jax.Array:
  """Smallest of ``pair_gaps`` (``inf`` without pairs)."""
  if pairs.shape[0] == 0:
    return jnp.asarray(jnp.inf, data.qpos.dtype)
  return pair_gaps(mjx_model, data, pairs).min().astype(data.qpos.dtype)


def pair_gaps(mjx_model, data, pairs: np.ndarray) -> jax.Array:
  """(pairs,) signed gaps between the two geoms of each of ``pairs`` (spheres, or a wall and a
  sphere) at the positions the step's collision detection saw (``geom_xpos`` is computed before
  integrating): what MJX's contacts hold as ``dist``, read the same way under either
  implementation."""
  xy = data.geom_xpos[:, :2]
  radius = mjx_model.geom_size[:, 0]
  a, b = pairs[:, 0], pairs[:, 1]
  spheres = jnp.linalg.norm(xy[a] - xy[b], axis=-1) - radius[a] - radius[b]
  plane = np.asarray(mjx_model.geom_type)[a] == mujoco.mjtGeom.mjGEOM_PLANE
  if not plane.any():
    return spheres
  inward = data.geom_xmat[a][:, :2, 2]  # a plane's normal is its z axis
  walls = jnp.sum((xy[b] - xy[a]) * inward, -1) - radius[b]
  return jnp.where(plane, walls, spheres)
