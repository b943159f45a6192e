"""Integration and contact settings (``Physics``): how MJX steps the scene, each choice a named
option (docs/physics.md says why each default)."""

import dataclasses
import math

from swarmjax.checks import require
from swarmjax.sim.params import Params

MATMUL_PRECISIONS = ("default", "high", "highest")
MJX_IMPLS = ("jax", "warp")
MASS_MATRICES = ("recomputed", "constant", "diagonal")
TRANSMISSIONS = ("mjx", "planar")
CONSTRAINTS = ("mjx", "planar")
CAMERAS = ("auto", "xla", "fused")
# Threads a program of the fused camera may take (Triton's warps of 32).
CAMERA_THREADS = (32, 64, 128, 256)
# The JAX backend where the fused camera compiles (through Pallas' Triton lowering); on any other
# it runs interpreted. "auto" picks it there (Physics.resolved_camera).
FUSED_CAMERA_BACKEND = "gpu"
# Contact rows the diagonal step's unrolled solve takes at most (its graph grows as rows^3 / 6);
# beyond them (Physics.contact_rows) it solves with a library Cholesky factorisation.
MAX_DIAGONAL_ROWS = 16
# How the contact rows follow the group (Physics.contact_rows_rule, contact_rows): "fixed" keeps
# max_contacts at every size; "half_the_robots" gives at least one row per two robots.
CONTACT_ROWS_RULES = ("fixed", "half_the_robots")


# SPEC section 3: bodies never interpenetrate more than this (m). The physics settings are
# justified against it (tests/test_world.py), the equivalence rule and the calibration score
# check it on every trial they run.
MAX_OVERLAP_M = 0.005


@dataclasses.dataclass(frozen=True)
class Physics:
  """MJX integration and actuation settings: velocity servos on each robot's forward, sideways
  and yaw axes, force-limited; ``timestep`` x ``substeps`` must equal ``Params.t_control``.
  Why each default: docs/physics.md. A default that changes trajectories is adopted only once it
  passes the equivalence rule there (``benchmarks/equivalence.py``)."""

  # 4 substeps of 25 ms with a 3 mm contact margin: 1.17x the rate of 5 substeps of 20 ms with
  # 2 mm on an H100, within the equivalence rule, the same 13 of 15 calibration claims.
  timestep: float = 0.025
  substeps: int = 4
  kv_forward: float = 30.0  # N s/m: velocity-servo gain along the heading
  kv_lateral: float = 30.0  # N s/m: holds the sideways speed at zero (no side slip)
  kv_yaw: float = 0.06  # N m s/rad
  force_forward: float = 2.0  # N, drive force limit
  force_lateral: float = 6.0  # N, tyre grip limit
  torque_yaw: float = 0.1  # N m
  integrator: str = "Euler"  # MuJoCo integrator (see the class docstring)
  solver: str = "Newton"  # MuJoCo constraint solver: Newton or CG
  # One Newton iteration is converged at 5 substeps and v_max 0.075, also in a pile-up; at the
  # default v_max 0.15 it is not, and 2 keep a pile-up into the nest inside the overlap bound
  # (tests/test_world.py).
  solver_iterations: int = 2
  ls_iterations: int = 1
  contact_solref: tuple = (0.02, 1.0)
  contact_solimp: tuple = (0.95, 0.99, 0.001, 0.5, 2.0)
  # Contact margin (m): two bodies start pushing apart once their gap falls below it, so an
  # impact that the softened contacts of a long timestep cannot stop in time (MuJoCo keeps a
  # contact's time constant at least two timesteps) ends shallower. 0 is MuJoCo's default.
  # Each geom carries half of it: MuJoCo C and MJX both add a pair's two geom margins. At the
  # default v_max two robots meeting head-on close 7.5 mm a substep of 25 ms, and how deep they
  # meet depends on the phase of their last substep apart (tests/test_world.py): with 2 mm up
  # to 4.98 mm, with the default 3 mm up to 4.35 mm, inside the 5 mm bound (at 5 substeps,
  # 6 mm a substep, 2 mm keep them within 3.9 mm). The first grid (``v1``) ran without one, the
  # grid in results/sweep with 2 mm at 5 substeps (``v2``).
  contact_margin: float = 0.003
  # JAX matmul precision of MJX's products (mass matrix, contact Jacobians, the Newton Hessian):
  # "default" lets H100/H200 use TF32 (10-bit mantissa), "highest" is float32 throughout; the
  # same on CPU (docs/physics.md).
  matmul_precision: str = "default"
  # Contact rows the solver gets per substep: 0 keeps every candidate pair (robots x robots,
  # nest, prey), k > 0 the k deepest (MJX's max_contact_points). Candidates beyond the k deepest
  # are apart and exert no force, so k above the most simultaneous touches changes no outcome; a
  # k too small lets bodies pass through each other, which the overlap bound (max_penetration)
  # catches. The default 8 is 8 times the most touches counted; it passes the equivalence rule
  # and reproduces the smoke tables of k = 0 to the bit.
  max_contacts: int = 8
  # How the rows follow the group size (CONTACT_ROWS_RULES, contact_rows): "half_the_robots", the
  # default, takes the larger of max_contacts and half the robots (rounded up), so up to 16
  # robots it is max_contacts and a crowd where each robot touches one other keeps a row per
  # contact. 40 robots on 2 CPU cores touch up to 20 pairs at once where they start, and with 8
  # rows the deepest overlap of 8 trials' first 15 s is 4.87 mm, with the rule's 20 2.03 mm; two
  # rings of 9 robots driven into the nest overlap 20.0 mm with 8 rows, 5.7 with 16 and 0.9 with
  # 24 (tests/test_world.py). "fixed": max_contacts at every size.
  contact_rows_rule: str = "half_the_robots"
  # MJX implementation: "jax" (MJX-JAX) or "warp" (MuJoCo Warp behind MJX's API; needs the
  # warp-lang package and, on the GPU, CUDA). Under "warp" every trial gets ``max_contacts``
  # constraint rows (the candidate count where 0) and the trials of one call share a pool of
  # ``warp_contact_pool`` contacts: contacts beyond it are dropped, which the overlap bound
  # catches; the default covers 8 contacts a trial at a batch of 8,192 (docs/physics.md).
  impl: str = "jax"
  warp_contact_pool: int = 65_536
  # The joint-space mass matrix: "recomputed" every substep (MJX's own step), or "constant":
  # factored once when the model is built and the stages that only recompute it (crb,
  # factor_m) and the bias and passive forces (com_vel, passive, rne) skipped. Exact up to float32
  # rounding: every robot's centre of mass lies on its hinge axis, there is no gravity, no
  # damping and no spring (tests/test_world.py checks it). "diagonal": constant, and since the
  # matrix is diagonal here (refused otherwise) the smooth acceleration is a division and the
  # Newton step solves through the contact rows (rows x rows, not nv x nv; no library
  # factorisation). MJX-JAX, Euler; "diagonal" also Newton. "diagonal" (with the planar
  # transmission) passes the equivalence rule at 2.59x the rate of MJX's own step.
  mass_matrix: str = "diagonal"
  # The actuators' transmission stage: "mjx" (MJX's site Jacobians, gathered every substep) or
  # "planar" (the same moments in closed form, a rotation by each robot's heading; exact for
  # this scene's drive). "planar" needs a mass_matrix other than "recomputed" (MJX's own step).
  transmission: str = "planar"
  # The constraint rows of the contacts: "mjx" (MJX's make_constraint: each contact point's
  # Jacobian built over the body tree, every substep) or "planar" (the same rows in closed form:
  # each robot's x and y slides take the contact normal, its hinge the normal's moment about
  # the robot's centre; exact for this scene's frictionless sphere contacts, refused for any
  # other model). Like "planar" transmission it needs a mass_matrix other than "recomputed".
  # "planar" passes the equivalence rule.
  constraint: str = "planar"
  # Not physics but the step's other implementation choice, kept here so that manifests,
  # ``--physics`` and the equivalence rule cover it: the camera as XLA's two passes over
  # (rays x objects) ("xla", perception.camera) or as one Pallas kernel a robot that skips the
  # objects out of range ("fused", swarmjax.sim.fused_camera; on a GPU through Triton, elsewhere
  # interpreted and slow). The same hits, distances within float32 rounding. "auto", the
  # default (the fused kernel passes the equivalence rule): "fused" on a GPU, "xla" on any other
  # backend (``resolved_camera``); a manifest records the device.
  camera: str = "auto"
  # Threads a program of the fused camera (one robot's rays; 32 a warp): an implementation
  # choice with the same outputs. Alone on an H100 at a crowded first step 32 threads run the
  # kernel 1.42x faster than the default 128, with XLA's distances bit for bit; on the whole step
  # it is not measured yet. Interpreted (off the GPU) it changes nothing.
  camera_threads: int = 128

  def __post_init__(self):
    require(self.impl in MJX_IMPLS, f"impl must be one of {MJX_IMPLS}, got {self.impl!r}")
    require(self.mass_matrix in MASS_MATRICES,
            f"mass_matrix must be one of {MASS_MATRICES}, got {self.mass_matrix!r}")
    require(self.impl == "jax" or (self.mass_matrix, self.transmission, self.constraint)
            == ("recomputed", "mjx", "mjx"),
            f"impl={self.impl!r} runs its own step: it needs mass_matrix='recomputed', "
            f"transmission='mjx' and constraint='mjx', got {self.mass_matrix!r}, "
            f"{self.transmission!r} and {self.constraint!r}")
    require(self.mass_matrix == "recomputed" or self.integrator == "Euler",
            f"mass_matrix={self.mass_matrix!r} needs integrator='Euler', got {self.integrator!r}")
    require(self.transmission in TRANSMISSIONS,
            f"transmission must be one of {TRANSMISSIONS}, got {self.transmission!r}")
    require(self.transmission == "mjx" or self.mass_matrix != "recomputed",
            f"mass_matrix='recomputed' runs MJX's own step, transmission included: it needs "
            f"transmission='mjx', got {self.transmission!r}")
    require(self.constraint in CONSTRAINTS,
            f"constraint must be one of {CONSTRAINTS}, got {self.constraint!r}")
    require(self.camera in CAMERAS, f"camera must be one of {CAMERAS}, got {self.camera!r}")
    require(self.contact_rows_rule in CONTACT_ROWS_RULES,
            f"contact_rows_rule must be one of {CONTACT_ROWS_RULES}, got "
            f"{self.contact_rows_rule!r}")
    require(self.camera_threads in CAMERA_THREADS,
            f"camera_threads must be one of {CAMERA_THREADS}, got {self.camera_threads!r}")
    require(self.constraint == "mjx" or self.mass_matrix != "recomputed",
            f"mass_matrix='recomputed' runs MJX's own step, constraint rows included: it needs "
            f"constraint='mjx', got {self.constraint!r}")
    require(self.mass_matrix != "diagonal" or 1 <= self.max_contacts <= MAX_DIAGONAL_ROWS,
            f"mass_matrix='diagonal' solves through the contact rows: it needs max_contacts in "
            f"[1, {MAX_DIAGONAL_ROWS}], got {self.max_contacts} (every candidate row: "
            f"mass_matrix='recomputed' with transmission='mjx')")
    require(self.mass_matrix != "diagonal" or self.solver == "Newton",
            f"mass_matrix='diagonal' needs solver='Newton', got {self.solver!r}")
    require(isinstance(self.warp_contact_pool, int) and self.warp_contact_pool >= 1,
            f"warp_contact_pool must be an int >= 1, got {self.warp_contact_pool}")
    require(isinstance(self.max_contacts, int) and self.max_contacts >= 0,
            f"max_contacts must be an int >= 0 (0: every candidate), got {self.max_contacts}")
    require(self.timestep > 0, f"timestep must be > 0, got {self.timestep}")
    require(0 <= self.contact_margin < 0.05,
            f"contact_margin must lie in [0, 0.05) m, got {self.contact_margin}")
    require(isinstance(self.substeps, int) and self.substeps >= 1,
             f"substeps must be an int >= 1, got {self.substeps}")
    for name in ("kv_forward", "kv_lateral", "kv_yaw", "force_forward", "force_lateral",
                 "torque_yaw"):
      require(getattr(self, name) > 0, f"{name} must be > 0, got {getattr(self, name)}")
    require(self.solver in ("Newton", "CG"), f"solver must be Newton or CG, got {self.solver!r}")
    require(self.integrator in ("Euler", "implicitfast"),
             f"integrator must be Euler or implicitfast, got {self.integrator!r}")
    require(self.matmul_precision in MATMUL_PRECISIONS,
             f"matmul_precision must be one of {MATMUL_PRECISIONS}, got {self.matmul_precision!r}")
    for name in ("solver_iterations", "ls_iterations"):
      value = getattr(self, name)
      require(isinstance(value, int) and value >= 1, f"{name} must be an int >= 1, got {value}")

  @classmethod
  def v1(cls) -> "Physics":
    """The physics the first full grid (results/sweep-v1) was made with: MJX's own step, one
    Newton iteration."""
    return cls(mass_matrix="recomputed", transmission="mjx", solver_iterations=1,
               contact_margin=0.0, constraint="mjx", camera="xla", substeps=5, timestep=0.02)

  @classmethod
  def v2(cls) -> "Physics":
    """The physics the calibrated model's full grid (results/sweep) was made with: 5 substeps
    of 20 ms, a 2 mm contact margin, MJX's contact rows and XLA's camera."""
    return cls(substeps=5, timestep=0.02, contact_margin=0.002, constraint="mjx", camera="xla")

  def contact_rows(self, n_robots: int) -> int:
    """Contact rows a substep of ``n_robots`` robots keeps (0: every candidate pair): see
    ``contact_rows_rule``."""
    if self.max_contacts == 0 or self.contact_rows_rule == "fixed":
      return self.max_contacts
    return max(self.max_contacts, math.ceil(n_robots / 2))

  def resolved_camera(self, backend: str) -> str:
    """The camera that runs on ``backend`` (jax.default_backend()): "auto" is "fused" where
    Triton compiles it (FUSED_CAMERA_BACKEND, a GPU), and "xla" elsewhere."""
    if self.camera != "auto":
      return self.camera
    return "fused" if backend == FUSED_CAMERA_BACKEND else "xla"

  def check(self, params: Params) -> None:
    """The substeps must add up to one control step."""
    require(math.isclose(self.timestep * self.substeps, params.t_control, rel_tol=1e-6),
             f"timestep x substeps ({self.timestep} x {self.substeps}) must equal t_control "
             f"({params.t_control})")

