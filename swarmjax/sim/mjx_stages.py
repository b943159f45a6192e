"""The fast MJX stages: closed-form replacements for MJX substep stages that this scene makes
exact, selected by ``Physics`` (``substep_function``).

This is the one module on MJX's private API (``mujoco.mjx._src``), whose internals change
between releases: it is written against mujoco and mujoco-mjx 3.17.0, which pyproject.toml pins.
Each stage equals MJX's own to float32 rounding (tests/test_world.py).
"""

import contextlib
import functools
import io

import jax
import jax.numpy as jnp
import numpy as np

from swarmjax.sim.physics import MAX_DIAGONAL_ROWS, Physics

with contextlib.redirect_stdout(io.StringIO()):  # MJX prints when the optional Warp is absent
  import mujoco
  from mujoco import mjx
  from mujoco.mjx._src import collision_driver, constraint, forward, smooth, solver, support

N_ACTUATORS_PER_ROBOT = 3  # forward, lateral, yaw

def mass_matrix(model) -> np.ndarray:
  """(nv, nv) joint-space mass matrix of ``model`` at ``qpos0``, from MuJoCo C: kinematics,
  centres of mass and the matrix alone. Not ``mj_forward``: at ``qpos0`` every robot sits at the
  origin, so collision would find every pair touching (5,050 contacts for 100 robots) and
  overflow MuJoCo's arena, fatally at some sizes."""
  data = mujoco.MjData(model)
  mujoco.mj_kinematics(model, data)
  mujoco.mj_comPos(model, data)
  mujoco.mj_makeM(model, data)
  full = np.zeros((model.nv, model.nv))
  mujoco.mj_fullM(model, data, full)
  return full


def dense_layout(model) -> bool:
  """Whether MJX keeps ``model``'s mass matrix dense ((nv, nv) ``M`` and ``qLD``), the layout
  every stage here reads and ``with_mass_matrix`` writes. Under ``opt.jacobian`` "auto" MuJoCo and
  MJX switch to the sparse layout from nv = 60 (and on a TPU at any size, ``support.is_sparse``);
  ``build_mjcf`` sets "dense", which both honour at every size."""
  return not support.is_sparse(model)


def with_mass_matrix(model, rest):
  """``rest`` carrying the mass matrix and its Cholesky factor (upper, as MJX's dense
  ``factor_m`` stores it) for ``constant_mass_step``."""
  full = mass_matrix(model)
  dtype = rest.qpos.dtype
  return rest.tree_replace({"_impl.M": jnp.asarray(full, dtype),
                            "_impl.qLD": jnp.asarray(np.linalg.cholesky(full).T, dtype)})


def planar_transmission(m, d):
  """``smooth.transmission`` for this scene's drive, in closed form: robot i's three actuators
  (forward, lateral, yaw; ``build_mjcf``) act on its dofs (x, y, heading) through the rotation
  by its heading, since each drive site sits on its body's hinge axis with the body's frame;
  lengths are 0 (no reference site). Equal to MJX's gathers of site Jacobians
  (tests/test_world.py)."""
  heading = d.qpos[2::N_ACTUATORS_PER_ROBOT]
  c, s = jnp.cos(heading), jnp.sin(heading)
  zero, one = jnp.zeros_like(c), jnp.ones_like(c)
  blocks = jnp.stack([jnp.stack([c, s, zero], -1), jnp.stack([-s, c, zero], -1),
                      jnp.stack([zero, zero, one], -1)], 1)  # (n, actuator, dof)
  n = heading.shape[0]
  moment = blocks[:, :, None, :] * jnp.eye(n, dtype=c.dtype)[:, None, :, None]
  return d.tree_replace({"actuator_length": jnp.zeros(m.nu, c.dtype),
                         "_impl.actuator_moment": moment.reshape(m.nu, m.nv)})


def check_planar_constraint(model) -> None:
  """Refuses a model that ``planar_constraint`` would get wrong: it needs every body to hang
  from the world on an x slide, a y slide and a z hinge (in that order, the hinge through the
  body's origin and centre of mass), frictionless (condim 1) contacts and no other constraint
  (equality, joint limit, friction loss, tendon)."""
  bodies = range(1, model.nbody)
  planar = all(
      model.body_parentid[b] == 0 and model.body_jntnum[b] == 3
      and list(model.jnt_type[model.body_jntadr[b]:model.body_jntadr[b] + 3]) == [
          mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE]
      and np.array_equal(model.jnt_axis[model.body_jntadr[b]:model.body_jntadr[b] + 3],
                         np.eye(3))
      and model.body_dofadr[b] == model.jnt_dofadr[model.body_jntadr[b]]
      and not np.any(model.jnt_pos[model.body_jntadr[b] + 2]) and not np.any(model.body_ipos[b])
      for b in bodies)
  colliding = np.asarray(model.geom_contype) | np.asarray(model.geom_conaffinity)
  other = (model.neq or model.ntendon or np.any(model.jnt_limited) or np.any(model.dof_frictionloss)
           or np.any(model.geom_condim[colliding > 0] != 1) or model.npair or model.nexclude)
  if not planar or other:
    raise ValueError("Physics.constraint='planar' needs robots on x, y slides and a z hinge "
                     "under the world, frictionless contacts and no other constraint; this model "
                     "is not of that kind")


def planar_constraint(m, d):
  """``constraint.make_constraint`` for this scene's contacts, in closed form: a frictionless
  contact's row is the normal applied to the contact point's Jacobian on each body, which here
  is the normal on the body's x and y slides and its moment about the body's centre on the hinge
  (``check_planar_constraint``), instead of a Jacobian built over the body tree for every
  contact. Stiffness, damping and impedance are MJX's own (``constraint._kbi``). Equal to
  MJX's rows up to float32 rounding (tests/test_world.py)."""
  c = d._impl.contact  # (rows,) after collision: the max_contacts deepest candidates
  body1, body2 = jnp.asarray(m.geom_bodyid)[c.geom[:, 0]], jnp.asarray(m.geom_bodyid)[c.geom[:, 1]]
  normal = c.frame[:, 0, :]
  column = jnp.arange(m.nv)

  def on_body(body):  # (rows, nv): the normal on the body's three dofs; the world has none
    arm = c.pos - d.xpos[body]
    moment = normal[:, 1] * arm[:, 0] - normal[:, 0] * arm[:, 1]
    first = jnp.asarray(m.body_dofadr)[body][:, None]
    row = (jnp.where(column == first, normal[:, :1], 0.0)
           + jnp.where(column == first + 1, normal[:, 1:2], 0.0)
           + jnp.where(column == first + 2, moment[:, None], 0.0))
    return jnp.where((body > 0)[:, None], row, 0.0)

  pos = c.dist - c.includemargin
  active = pos < 0
  jac = (on_body(body2) - on_body(body1)) * active[:, None]
  invweight0 = jnp.asarray(m.body_invweight0)[:, 0]
  k, b, imp = jax.vmap(lambda solref, solimp, p: constraint._kbi(m, solref, solimp, p))(
      c.solref, c.solimp, pos)
  r = jnp.maximum((invweight0[body1] + invweight0[body2]) * (1 - imp) / imp, mujoco.mjMINVAL)
  pos_aref = pos * active
  return d.tree_replace({"_impl.efc_J": jac, "_impl.efc_D": 1 / r,
                         "_impl.efc_aref": -b * (jac @ d.qvel) - k * imp * pos_aref,
                         "_impl.efc_pos": pos_aref + c.includemargin,
                         "_impl.efc_margin": c.includemargin,
                         "_impl.efc_frictionloss": jnp.zeros_like(pos)})


def _positions_and_actuation(m, d, transmission, constraint_rows):
  """MJX's position stages (kinematics, centres of mass, collision, constraint rows, the
  transmission) and the actuators' forces, where the mass matrix needs no update: the actuator
  velocities come straight from the moments, as ``com_vel`` is skipped."""
  d = smooth.kinematics(m, d)
  d = smooth.com_pos(m, d)
  d = collision_driver.collision(m, d)
  d = constraint_rows(m, d)
  d = transmission(m, d)
  d = d.tree_replace({"_impl.actuator_velocity": d._impl.actuator_moment @ d.qvel})
  return forward.fwd_actuation(m, d)


def constant_mass_step(m, d, transmission=smooth.transmission,
                       constraint_rows=constraint.make_constraint):
  """``mjx.step`` (MJX 3.17's stages, Euler integrator) less ``crb`` and ``factor_m``, which
  only recompute the mass matrix, and ``com_vel``, ``passive`` and ``rne``, which only compute
  bias and passive forces: in this scene every centre of mass lies on its hinge axis and there is
  no gravity, damping or spring, so the matrix ``d`` carries (``with_mass_matrix``) holds in every
  state and those forces are zero."""
  d = _positions_and_actuation(m, d, transmission, constraint_rows)
  d = forward.fwd_acceleration(m, d)
  d = d.replace(qacc=d.qacc_smooth) if d._impl.efc_J.size == 0 else solver.solve(m, d)
  return forward.euler(m, d)


def check_diagonal_mass(model) -> None:
  """Refuses a model whose mass matrix is not diagonal or that has joint damping: what
  ``diagonal_mass_step`` assumes (each robot's slide and hinge axes are the body's principal axes,
  and there are no damping terms for the Euler integrator to treat implicitly)."""
  full = mass_matrix(model)
  if np.count_nonzero(full - np.diag(np.diag(full))) or np.any(model.dof_damping):
    raise ValueError("Physics.mass_matrix='diagonal' needs a diagonal mass matrix and no joint "
                     "damping; this model has neither guarantee")


def _cholesky_solve(s, b):
  """``s^-1 b`` for a small symmetric positive definite ``s`` (n, n) and ``b`` (n,), written
  entry by entry (Cholesky factor, then the two substitutions): no reduction and no library
  call, so under ``vmap`` XLA can fuse the whole solve into elementwise kernels over the batch.
  The graph grows as n^3 / 6: beyond ``MAX_DIAGONAL_ROWS`` it is a library factorisation."""
  if s.shape[-1] > MAX_DIAGONAL_ROWS:
    return jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(s, lower=True), b)
  n = s.shape[-1]
  low = {}
  for j in range(n):
    low[j, j] = jnp.sqrt(s[j, j] - sum(low[j, k] ** 2 for k in range(j)))
    for i in range(j + 1, n):
      low[i, j] = (s[i, j] - sum(low[i, k] * low[j, k] for k in range(j))) / low[j, j]
  y = []
  for j in range(n):  # low y = b
    y.append((b[j] - sum(low[j, k] * y[k] for k in range(j))) / low[j, j])
  x = [None] * n
  for j in reversed(range(n)):  # low^T x = y
    x[j] = (y[j] - sum(low[k, j] * x[k] for k in range(j + 1, n))) / low[j, j]
  return jnp.stack(x)


def _woodbury_gradient(m, d, ctx):
  """MJX's ``_update_gradient`` for Newton with a diagonal mass matrix ``M``: the Hessian is
  ``M + A^T A`` with ``A = sqrt(D * active) J`` (rows: constraints), so its inverse applied to the
  gradient needs one (rows x rows) solve, ``I + A M^-1 A^T``, instead of an (nv x nv) one."""
  grad = ctx.Ma - d.qfrc_smooth - ctx.qfrc_constraint
  m_inv = 1.0 / jnp.diagonal(d._impl.M)
  rows = d._impl.efc_J * jnp.sqrt(d._impl.efc_D * ctx.active)[:, None]
  scaled = rows * m_inv
  small = jnp.eye(rows.shape[0], dtype=rows.dtype) + scaled @ rows.T
  mgrad = m_inv * grad - scaled.T @ _cholesky_solve(small, scaled @ grad)
  return ctx.replace(grad=grad, Mgrad=mgrad)


def _diagonal_newton_solve(m, d):
  """MJX 3.17's ``solver.solve`` (Newton, warm start, its line search and constraint update)
  with ``_woodbury_gradient`` for its gradient step."""

  def with_gradient(ctx):
    ctx = _woodbury_gradient(m, d, ctx)
    return ctx.replace(search=-ctx.Mgrad)

  def cond(ctx):
    improvement = solver._rescale(m, d, ctx.prev_cost - ctx.cost)
    gradient = solver._rescale(m, d, jnp.linalg.norm(ctx.grad))
    done = (ctx.solver_niter >= m.opt.iterations) | (improvement < m.opt.tolerance)
    return ~(done | (gradient < m.opt.tolerance))

  def body(ctx):
    ctx = solver._update_constraint(m, d, solver._linesearch(m, d, ctx))
    return with_gradient(ctx).replace(solver_niter=ctx.solver_niter + 1)

  warm_start = solver.Context.create(m, d.replace(qacc=d.qacc_warmstart), grad=False)
  smooth_start = solver.Context.create(m, d.replace(qacc=d.qacc_smooth), grad=False)
  d = d.replace(qacc=jnp.where(warm_start.cost < smooth_start.cost, d.qacc_warmstart,
                               d.qacc_smooth))
  ctx = with_gradient(solver.Context.create(m, d, grad=False))
  ctx = body(ctx) if m.opt.iterations == 1 else jax.lax.while_loop(cond, body, ctx)
  return d.tree_replace({"qfrc_constraint": ctx.qfrc_constraint, "qacc": ctx.qacc,
                         "_impl.efc_force": ctx.efc_force})


def diagonal_mass_step(m, d, transmission=smooth.transmission,
                       constraint_rows=constraint.make_constraint):
  """``constant_mass_step`` for a diagonal mass matrix (``check_diagonal_mass``): the smooth
  acceleration is a division (of the actuators' and applied joint forces: swarmjax never sets
  ``xfrc_applied``), the Newton step's linear solve goes through the contact rows
  (``_woodbury_gradient``), and the Euler step adds ``dt * qacc`` without refactoring ``M`` for
  damping, which is zero. Equal to MJX's step up to float32 rounding (tests/test_world.py)."""
  d = _positions_and_actuation(m, d, transmission, constraint_rows)
  qfrc_smooth = d.qfrc_actuator + d.qfrc_applied  # no Cartesian force is applied in this scene
  d = d.replace(qfrc_smooth=qfrc_smooth, qacc_smooth=qfrc_smooth / jnp.diagonal(d._impl.M))
  d = d.replace(qacc=d.qacc_smooth) if d._impl.efc_J.size == 0 else _diagonal_newton_solve(m, d)
  return forward._advance(m, d, d.act_dot, d.qacc)


# Physics.mass_matrix -> the substep that stands in for MJX's own ("recomputed": mjx.step, which
# keeps its own transmission and constraint rows); Physics.transmission and Physics.constraint
# -> that substep's transmission and constraint-row stages.
CONSTANT_MASS_STEPS = {"constant": constant_mass_step, "diagonal": diagonal_mass_step}
TRANSMISSION_STAGES = {"mjx": smooth.transmission, "planar": planar_transmission}
CONSTRAINT_ROW_STAGES = {"mjx": constraint.make_constraint, "planar": planar_constraint}


def substep_function(physics: Physics, model=None):
  """The substep ``(mjx_model, data) -> data`` that ``physics`` selects: MJX's own step where
  ``model`` (a MuJoCo or MJX model) is given and its layout is not dense (``dense_layout``), as the
  fast stages could not read it (``world.build_model`` says so when it builds such a model)."""
  if physics.mass_matrix == "recomputed" or (model is not None and not dense_layout(model)):
    return mjx.step
  return functools.partial(CONSTANT_MASS_STEPS[physics.mass_matrix],
                           transmission=TRANSMISSION_STAGES[physics.transmission],
                           constraint_rows=CONSTRAINT_ROW_STAGES[physics.constraint])

