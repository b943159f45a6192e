"""Parameters, physics settings and experimental setups, with validation.

Three kinds of input are kept apart:
  * ``Setup`` (robot count, strategy, prey) and ``Params``/``Physics`` are static: they shape the
    traced program and the MJX model, so changing one recompiles;
  * the two swept probabilities are arrays handed to the compiled batch (one compile, whole grid);
  * the contact physics lives in the MJX model built from ``Setup``, ``Params`` and ``Physics``.
Every number of docs/model.md (section 2) is a field here with its default, and every open
reading of the thesis a field of ``Model`` (docs/model.md, "Open readings").
"""

import dataclasses
import math
from typing import Optional

# Multipliers of a positioned chain-member's behaviour terms (each times its gain of Params):
# adjust distance to the previous member (g_ad), avoid collisions (g_ac), adjust angle (g_al),
# merge (g_me), and move perpendicular for the last member that sees no explorer (g_mp_last).
# A new strategy is one more row.
MEMBER_TERMS = ("adjust", "avoid", "align", "merge", "lead")
STRATEGY_TERMS = {
    "static": dict(adjust=0.0, avoid=0.0, align=0.0, merge=0.0, lead=0.0),
    "aligning": dict(adjust=1.0, avoid=1.0, align=1.0, merge=1.0, lead=0.0),
    "moving": dict(adjust=1.0, avoid=1.0, align=1.0, merge=1.0, lead=1.0),
}

# Condition 2 (a chain-member leaves its chain), readings of "only the previous chain colour
# detected": index = Knobs.code("leave_rule").
LEAVE_RULES = (
    "only_previous",  # the previous member is perceived, and nothing of any other colour
    "nothing_else",  # nothing of any colour but the previous one (the previous may be unseen)
    "tail_no_explorer",  # the two restrictions the thesis explains: no next colour (the robot
    # is a tail), no robot with its LEDs off (explorers rely on it); and no prey
)
# A joiner (CHAIN_LAST, not yet positioned) goes back to exploring when...
JOINER_GIVE_UP = (
    "crowded_or_lost",  # ...it perceives more than one chain-member, or loses its previous one
    "lost",  # ...it loses its previous member
)
# A joiner (CHAIN_LAST, not yet positioned) finds its place at d_chain from its previous member...
JOINER_MOTION = (
    "away",  # ...moving straight away from it (adjust distance to d_chain, avoid collisions)
    "circling",  # ...with the explorer's behaviours and d_chain as their distance: adjust
    # distance, move perpendicular (clockwise round it, gain g_mp) and avoid collisions, so it
    # spirals out round the member it joined
)
# A positioned chain-member aligns (adjust angle, eq. 3.6) between its previous member and...
ALIGN_NEXT = (
    "closest",  # ...the closest robot of the next colour (the thesis's "closest ones")
    "beyond",  # ...the closest one of the next colour on its far side: more than 90 degrees
    # from the previous member's bearing, so a member of a chain alongside is not its next
)
# The first member of a chain, whose previous is the nest, aligns (adjust angle, eq. 3.6)...
HEAD_ALIGN = (
    "with_nest",  # ...between the nest and its next member, as any member between its neighbours
    "never",  # ...never: the nest is its reference for distance alone; members from the second on
    # align
)
# Condition 3 compares d_merge (3 cm) with the distance between two same-colour members...
MERGE_DISTANCE = (
    "body_gap",  # ...between their bodies, |c_i - c_j| - 2 r_sbot: touching members merge
    "perceived",  # ...as the camera returns it, to the other's rim (|c_i - c_j| - r_sbot), as
    # every other distance of the thesis: at least r_sbot (5.9 cm) at contact, so a merge never
    # completes and only the attraction (eq. 3.7) acts
)
# Condition 1 (a join needs exactly one chain-member perceived) and the crowded give-up (a
# joiner that perceives more than one) count...
JOIN_COUNT = (
    "with_nest",  # ...the nest as a chain-member: an explorer that sees the nest and a first
    # member sees two, so it joins a first member only once the nest is out of view
    "robots",  # ...lit robots only, and the nest only where no lit robot is in view (it is
    # where a robot that perceives no chain connects itself)
)
# A positioned chain-member that perceives no robot and not the nest (condition 6)...
MEMBER_ALONE = (
    "stays",  # ...keeps its place and its LEDs
    "lost",  # ...turns its LEDs off and is lost (LOST_ROBOTS), a backward explorer once found
)


@dataclasses.dataclass(frozen=True)
class Model:
  """Readings of the thesis where it is open (docs/model.md says why each default).

  leave_rule: condition 2, one of LEAVE_RULES; joiner_give_up: one of JOINER_GIVE_UP;
  member_alone: one of MEMBER_ALONE; align_next: one of ALIGN_NEXT; head_align: one of
  HEAD_ALIGN; joiner_motion: one of JOINER_MOTION; merge_distance: one of MERGE_DISTANCE;
  join_count: one of JOIN_COUNT.
  """

  leave_rule: str = "tail_no_explorer"
  joiner_give_up: str = "crowded_or_lost"
  member_alone: str = "stays"
  align_next: str = "closest"
  head_align: str = "with_nest"
  joiner_motion: str = "circling"
  merge_distance: str = "body_gap"
  join_count: str = "with_nest"

  def __post_init__(self):
    for name, choices in CHOICES.items():
      value = getattr(self, name)
      if value not in choices:
        raise ValueError(f"model option {name} must be one of {', '.join(choices)}; "
                         f"got {value!r}")

  @classmethod
  def v1(cls) -> "Model":
    """The readings the first full grid (results/sweep-v1) was made with (the project's first)."""
    return cls(leave_rule="only_previous", joiner_give_up="crowded_or_lost",
               member_alone="stays", align_next="closest", head_align="with_nest",
               joiner_motion="away", merge_distance="body_gap", join_count="with_nest")


# Model fields whose default moved after records were written without them: such a record is read
# with this value (what the code that wrote it did).
MODEL_BEFORE_ITS_FIELD = {"joiner_motion": "away"}

CHOICES = {"leave_rule": LEAVE_RULES, "joiner_give_up": JOINER_GIVE_UP,
           "member_alone": MEMBER_ALONE, "align_next": ALIGN_NEXT, "head_align": HEAD_ALIGN,
           "joiner_motion": JOINER_MOTION, "merge_distance": MERGE_DISTANCE,
           "join_count": JOIN_COUNT}

STRATEGIES = tuple(STRATEGY_TERMS)
GRID_PROBABILITIES = (0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
GOAL_SEARCH_CHAIN_LENGTHS = (3, 4, 5, 6, 7, 8)
# The thesis labels the six formula distances in steps of 45 cm.
GOAL_SEARCH_LABELS_CM = (180, 225, 270, 315, 360, 405)


@dataclasses.dataclass(frozen=True)
class Params:
  """Model parameters (SI units). Defaults: docs/model.md, section 2."""

  r_sbot: float = 0.059
  body_height: float = 0.06
  r_nest: float = 0.12
  r_prey: float = 0.12
  d_camera: float = 0.50
  d_chain: float = 0.40
  d_expl: float = 0.15
  d_lost: float = 0.10
  d_merge: float = 0.03  # to a body gap by default (Model.merge_distance; docs/model.md)
  # Table 3.3 prints 0.075, but the thesis's own 10-15 s circle round the nest (B1) needs about
  # twice that (a circle at d_expl is 1.7-1.9 m): 0.15 gives 15.1 s, and with the circling joiner
  # and g_mp_last below the calibration holds 13 of 15 claims against 10 (docs/calibration.md,
  # "Fifteenth round"). Moved for that contradiction.
  v_max: float = 0.15
  t_control: float = 0.1
  g_ad: float = 5.0
  g_mp: float = 1.0
  g_ac: float = 1.0
  g_al: float = 1.0
  g_me: float = 1.0
  # Move perpendicular of the moving strategy's last member: 3.4.3.2 prints 0.7, but with it a
  # lone chain of three turns twice in five minutes even at v_max 0.075, where the thesis reports
  # once (B2), and longer chains fold; at the default v_max, 0.175 turns it 0.79 times
  # (docs/calibration.md).
  g_mp_last: float = 0.175
  camera_bins: int = 360
  n_proximity: int = 16
  proximity_range: float = 0.10  # from the body edge
  wheel_separation: float = 0.10
  robot_mass: float = 0.66
  camera_distance_noise: float = 0.02  # sd, as a fraction of the distance
  # Probability per step that a perceived object's whole colour is misread. 0: the thesis's
  # camera adds noise per degree, and a robot 50 cm away spans 14 degrees (docs/model.md).
  camera_colour_noise: float = 0.0
  proximity_noise: float = 0.02  # sd on each activation
  r_init: float = 0.50

  def __post_init__(self):
    positive = ("r_sbot", "body_height", "r_nest", "r_prey", "d_camera", "d_chain", "d_expl",
                "d_lost", "d_merge", "v_max", "t_control", "proximity_range",
                "wheel_separation", "robot_mass", "r_init")
    for name in positive:
      require(getattr(self, name) > 0, f"{name} must be > 0, got {getattr(self, name)}")
    for name in ("g_ad", "g_mp", "g_ac", "g_al", "g_me", "g_mp_last", "camera_distance_noise",
                 "proximity_noise"):
      require(getattr(self, name) >= 0, f"{name} must be >= 0, got {getattr(self, name)}")
    require(0 <= self.camera_colour_noise <= 1,
             f"camera_colour_noise must be in [0, 1], got {self.camera_colour_noise}")
    for name in ("camera_bins", "n_proximity"):
      value = getattr(self, name)
      require(isinstance(value, int) and value >= 1, f"{name} must be an int >= 1, got {value}")
    require(self.r_init > self.r_nest + self.r_sbot,
             f"r_init ({self.r_init}) must exceed r_nest + r_sbot ({self.r_nest + self.r_sbot})")

  @classmethod
  def v1(cls) -> "Params":
    """The parameters the first full grid (results/sweep-v1) was made with."""
    return cls(**V1_PARAM_VALUES)

  def noise_free(self) -> "Params":
    """The same parameters with every noise level set to zero."""
    return dataclasses.replace(self, camera_distance_noise=0.0, camera_colour_noise=0.0,
                               proximity_noise=0.0)

  def prey_distance(self, chain_length: int) -> float:
    """Nest edge to prey edge that a chain of ``chain_length`` aligned members just spans."""
    n = chain_length
    return n * self.d_chain + (n - 1) * self.r_sbot + self.d_camera

  def prey_distance_for_label(self, label_cm: float) -> float:
    """Metres for a prey label: the thesis's six labels stand for their formula distances; any
    other value is plain cm from the nest's edge to the prey's edge."""
    lengths = dict(zip(GOAL_SEARCH_LABELS_CM, GOAL_SEARCH_CHAIN_LENGTHS))
    if label_cm in lengths:
      return self.prey_distance(lengths[label_cm])
    return label_cm / 100


# Values of the first full grid for the fields whose default the calibration may move.
V1_PARAM_VALUES = {"v_max": 0.075, "camera_colour_noise": 0.01, "camera_distance_noise": 0.02,
                   "g_mp_last": 0.7}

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
# Physics fields whose behaviour, before the field existed, was not its default of now: a
# manifest or table that predates one is read with this value.
PHYSICS_BEFORE_ITS_FIELD = {"matmul_precision": "default", "mass_matrix": "recomputed",
                            "transmission": "mjx", "contact_margin": 0.0, "constraint": "mjx",
                            "camera": "xla"}
# Contact rows the diagonal step's unrolled solve takes at most (its graph grows as rows^3 / 6).
MAX_DIAGONAL_ROWS = 16


# SPEC section 3: bodies never interpenetrate more than this (m). The physics settings are
# justified against it (tests/test_world.py), the equivalence rule and the calibration score
# check it on every trial they run.
MAX_OVERLAP_M = 0.005


@dataclasses.dataclass(frozen=True)
class Physics:
  """MJX integration and actuation settings: velocity servos on each robot's forward, sideways
  and yaw axes, force-limited; ``timestep`` x ``substeps`` must equal ``Params.t_control``.
  Why each default (measured): benchmarks/NOTES.md, "Physics settings"."""

  # 4 substeps of 25 ms, since they passed issue 16's equivalence rule with a 3 mm contact
  # margin (H100, 2026-12-21: 1.17x the rate of 5 substeps of 20 ms with 2 mm, the same 13 of 15
  # calibration claims; benchmarks/NOTES.md, "Four substeps with a 3 mm margin, adopted").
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
  # One Newton iteration is converged at 5 substeps and v_max 0.075, also in a pile-up; at 3
  # substeps or at the default v_max 0.15 it is not (benchmarks/scene_pileup.py): 2 keeps the
  # deepest overlap of the calibration grid at 4.65 mm (docs/calibration.md, "Fourteenth round").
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
  # 6 mm a substep, 2 mm kept them within 3.9 mm). The first grid and the partial grid of
  # b9578e3 ran without one, the grid in results/sweep with 2 mm at 5 substeps (``v2``).
  contact_margin: float = 0.003
  # JAX matmul precision of MJX's products (mass matrix, contact Jacobians, the Newton Hessian):
  # "default" lets H100/H200 use TF32 (10-bit mantissa), "highest" is float32 throughout; the
  # same on CPU. benchmarks/NOTES.md ("TF32") has what each gives on the GPU.
  matmul_precision: str = "default"
  # Contact rows the solver gets per substep: 0 keeps every candidate pair (robots x robots,
  # nest, prey), k > 0 the k deepest (MJX's max_contact_points). Candidates beyond the k deepest
  # are apart and exert no force, so k above the most simultaneous touches changes no outcome; a
  # k too small lets bodies pass through each other, which the overlap bound (max_penetration)
  # catches. The default 8 is 8 times the most touches counted; it passed issue 16's equivalence
  # rule on the GPU and reproduces the smoke tables of k = 0 to the bit (benchmarks/NOTES.md,
  # "Count first: contact rows and kernels" and its outcome).
  max_contacts: int = 8
  # MJX implementation: "jax" (MJX-JAX) or "warp" (MuJoCo Warp behind MJX's API; needs the
  # warp-lang package and, on the GPU, CUDA). Under "warp" every trial gets ``max_contacts``
  # constraint rows (the candidate count where 0) and the trials of one call share a pool of
  # ``warp_contact_pool`` contacts: contacts beyond it are dropped, which the overlap bound
  # catches; the default covers 8 contacts a trial at a batch of 8,192. benchmarks/NOTES.md
  # ("MJX-Warp") has what it gives.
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
  # transmission) is the default since it passed issue 16's equivalence rule at 2.59x the rate
  # of MJX's own step (benchmarks/NOTES.md, "The diagonal mass matrix").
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
  # "planar" is the default since it passed issue 16's equivalence rule (2026-12-21, H100;
  # benchmarks/NOTES.md, "The closed-form contact rows").
  constraint: str = "planar"
  # Not physics but the step's other implementation choice, kept here so that manifests,
  # ``--physics`` and issue 16's equivalence rule cover it: the camera as XLA's two passes over
  # (rays x objects) ("xla", perception.camera) or as one Pallas kernel a robot that skips the
  # objects out of range ("fused", swarmjax.fused_camera; on a GPU through Triton, elsewhere
  # interpreted and slow). The same hits, distances within float32 rounding. "auto", the
  # default since the fused kernel passed the equivalence rule (2026-12-21, H100): "fused" on a
  # GPU, "xla" on any other backend (``resolved_camera``); a manifest records the device.
  camera: str = "auto"
  # Threads a program of the fused camera (one robot's rays; 32 a warp): an implementation
  # choice with the same outputs. 128 is what the kernel was adopted with; alone on an H100 at the
  # crowded first step 32 threads ran it 1.42x faster, with XLA's distances bit for bit
  # (benchmarks/NOTES.md, "The committed defaults on issue 16's card"): the next lever, not
  # yet run on the whole step. Interpreted (off the GPU) it changes nothing.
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


@dataclasses.dataclass(frozen=True)
class Setup:
  """One experimental setup: robot count, chain strategy and prey.

  ``prey_distance`` is measured from the nest's edge to the prey's edge, in metres; ``None``
  means no prey (chain formation). The prey sits on the positive x axis. The strategy does not
  shape the compiled program (it reaches it as data, swarmjax.knobs): ``scene()`` is the part
  that does, and ``strategy=None`` stands for a scene whose trials choose their own.
  """

  n_robots: int
  strategy: Optional[str]
  prey_distance: Optional[float] = None

  def __post_init__(self):
    require(isinstance(self.n_robots, int) and not isinstance(self.n_robots, bool)
             and self.n_robots >= 1, f"n_robots must be an int >= 1, got {self.n_robots!r}")
    require(self.strategy is None or self.strategy in STRATEGIES,
             f"unknown strategy {self.strategy!r}; choose one of {', '.join(STRATEGIES)}")
    if self.prey_distance is not None:
      require(math.isfinite(self.prey_distance) and self.prey_distance > 0,
               "prey_distance (nest edge to prey edge) must be > 0: a prey inside or touching "
               f"the nest is not a goal; got {self.prey_distance}")

  @property
  def has_prey(self) -> bool:
    return self.prey_distance is not None

  def scene(self) -> "Setup":
    """What one compiled program simulates: the robots and the prey, any strategy."""
    return dataclasses.replace(self, strategy=None)

  def check(self, params: Params) -> None:
    """Checks that the robots fit the placement disc; raises ValueError if not."""
    free_area = math.pi * (params.r_init**2 - (params.r_nest + params.r_sbot)**2)
    robot_area = self.n_robots * math.pi * params.r_sbot**2
    # Random sequential placement jams near 55% cover; stay well below it.
    require(robot_area <= 0.35 * free_area,
             f"{self.n_robots} robots of radius {params.r_sbot} m do not fit at random within "
             f"r_init={params.r_init} m of the nest (cover {robot_area / free_area:.0%} > 35%); "
             "raise r_init")


def as_recorded(kind, recorded: dict) -> dict:
  """Every field of ``kind`` (``Model`` or ``Physics``) for a record that may predate some: a
  field it lacks takes the value the code that wrote it used (``MODEL_BEFORE_ITS_FIELD``,
  ``PHYSICS_BEFORE_ITS_FIELD``, else the default), so such a record reads as it ran."""
  before = {Model: MODEL_BEFORE_ITS_FIELD, Physics: PHYSICS_BEFORE_ITS_FIELD}[kind]
  return {**dataclasses.asdict(kind()), **before, **recorded}


def setup_id(experiment: str, strategy: str, n_robots: int,
             prey_label_cm: Optional[float] = None) -> str:
  """The name of a setup's table: ``chain_formation-moving-n10``, ``goal_search-static-d180``
  (a prey label of 247.5 cm reads ``d247p5``)."""
  if prey_label_cm is None:
    return f"{experiment}-{strategy}-n{n_robots}"
  return f"{experiment}-{strategy}-d{prey_label_cm:g}".replace(".", "p")


def check_probabilities(name: str, values) -> None:
  """Swept probabilities must lie in (0, 1]."""
  import numpy as np
  values = np.asarray(values, dtype=float)
  bad = values[~((values > 0) & (values <= 1))]
  require(bad.size == 0, f"{name} must lie in (0, 1]; got {bad[:5].tolist()}")


def count(n: int, noun: str) -> str:
  """'1 setup', '3 setups'."""
  return f"{n:,} {noun}" if n == 1 else f"{n:,} {noun}s"


def require(ok: bool, message: str) -> None:
  """Raises ValueError(message) unless ``ok``: the one check of inputs before any compute."""
  if not ok:
    raise ValueError(message)
