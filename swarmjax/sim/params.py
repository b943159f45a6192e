"""The model's parameters (``Params``, SI units) and the thesis's grid and prey distances."""

import dataclasses

from swarmjax.checks import require

GRID_PROBABILITIES = (0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
GOAL_SEARCH_CHAIN_LENGTHS = (3, 4, 5, 6, 7, 8)
# The thesis labels the six formula distances in steps of 45 cm.
GOAL_SEARCH_LABELS_CM = (180, 225, 270, 315, 360, 405)


PREY_DISTANCE_BETWEEN = ("rims", "centres")
# The walls round the plane (Params.arena; swarmjax.sim.arena): none, a square, or a circle (a
# regular polygon of ARENA_CIRCLE_SIDES walls tangent to it), centred on the nest.
ARENAS = ("none", "square", "circle")
# How the placement disc's radius follows the group (Params.r_init_rule, placement_radius):
# "fixed" keeps r_init; "scaled" grows it past the thesis's largest group so that the robots
# cover the disc as much as the thesis's 10 robots cover its 0.5 m disc.
R_INIT_RULES = ("fixed", "scaled")
# The thesis's placement (5 and 10 robots within 0.5 m of the nest's centre; section 7 of
# docs/model.md): the largest group and the cover of its disc, the robots' area over the
# disc's free annulus (outside r_nest + r_sbot), 10 * 0.059^2 / (0.5^2 - 0.179^2) = 15.97%.
THESIS_LARGEST_GROUP = 10
THESIS_PLACEMENT_COVER = 10 * 0.059**2 / (0.50**2 - (0.12 + 0.059)**2)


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
  # and g_mp_last below the calibration holds 13 of 15 claims against 10 (docs/calibration.md).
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
  # How the placement disc grows with the group (R_INIT_RULES, placement_radius): "scaled", the
  # default, keeps r_init up to the thesis's 10 robots and beyond them widens the disc so that
  # the robots cover it as the thesis's 10 cover 0.5 m (never below r_init); "fixed" keeps r_init
  # at every size (a group too crowded for it is refused, Setup.check).
  r_init_rule: str = "scaled"
  # What the goal-search prey distance spans (PREY_DISTANCE_BETWEEN): the thesis's formula
  # n*d_chain + (n-1)*r_sbot + d_camera is the reach of n aligned members from the nest's rim to
  # the prey's rim under the perceived-distance reading ("rims"); the thesis says only that the
  # prey lies at d_prey from the nest, which read between centres ("centres") puts it
  # r_nest + r_prey nearer.
  prey_distance_between: str = "rims"
  # The environment beyond the thesis's empty plane (swarmjax.sim.arena): walls (ARENAS) at
  # arena_size from the nest's centre (half the side of the square, the circle's radius), and the
  # static obstacles a setup asks for (Setup.n_obstacles): cylinders of radius r_obstacle drawn
  # per seed within obstacle_field of the nest's centre, with at least obstacle_gap of free space
  # (more than a robot's width) between any two of them and between one and the prey or a wall,
  # and obstacle_gap beyond the start disc (the disc the robots' centres start in).
  arena: str = "none"
  arena_size: float = 5.0
  r_obstacle: float = 0.10
  obstacle_field: float = 3.0
  obstacle_gap: float = 0.15
  # Prey that comes and goes (Setup.dynamic_prey; swarmjax.sim.prey): a prey leaves once
  # connected members have perceived it for prey_hold_s in all, or prey_timeout_s after it
  # appeared, and the next one appears.
  prey_hold_s: float = 30.0
  prey_timeout_s: float = 300.0

  def __post_init__(self):
    positive = ("r_sbot", "body_height", "r_nest", "r_prey", "d_camera", "d_chain", "d_expl",
                "d_lost", "d_merge", "v_max", "t_control", "proximity_range",
                "wheel_separation", "robot_mass", "r_init", "arena_size", "r_obstacle",
                "obstacle_field", "obstacle_gap", "prey_hold_s", "prey_timeout_s")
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
    require(self.prey_distance_between in PREY_DISTANCE_BETWEEN,
            f"prey_distance_between must be one of {', '.join(PREY_DISTANCE_BETWEEN)}, got "
            f"{self.prey_distance_between!r}")
    for name in ("prey_hold_s", "prey_timeout_s"):
      require(getattr(self, name) >= self.t_control,
              f"{name} must be at least one control step ({self.t_control} s), got "
              f"{getattr(self, name)}")
    require(self.arena in ARENAS,
            f"arena must be one of {', '.join(ARENAS)}, got {self.arena!r}")
    require(self.r_init_rule in R_INIT_RULES,
            f"r_init_rule must be one of {', '.join(R_INIT_RULES)}, got {self.r_init_rule!r}")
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

  def placement_radius(self, n_robots: int) -> float:
    """Radius (m) of the disc round the nest's centre where ``n_robots`` start
    (``r_init_rule``): ``r_init``, or under "scaled" for more than THESIS_LARGEST_GROUP robots
    the larger of ``r_init`` and the radius at which they cover the disc's free annulus by
    THESIS_PLACEMENT_COVER, sqrt((r_nest + r_sbot)^2 + n r_sbot^2 / cover)."""
    if self.r_init_rule == "fixed" or n_robots <= THESIS_LARGEST_GROUP:
      return self.r_init
    inner = self.r_nest + self.r_sbot
    scaled = (inner**2 + n_robots * self.r_sbot**2 / THESIS_PLACEMENT_COVER) ** 0.5
    return max(self.r_init, scaled)

  def prey_distance(self, chain_length: int) -> float:
    """The thesis's prey distance for ``chain_length`` members: nest edge to prey edge that a
    chain of that many aligned members just spans (measured as ``prey_distance_between``)."""
    n = chain_length
    return n * self.d_chain + (n - 1) * self.r_sbot + self.d_camera

  def prey_distance_for_label(self, label_cm: float) -> float:
    """Metres for a prey label: the thesis's six labels stand for their formula distances; any
    other value is plain cm (between rims or centres, as ``prey_distance_between``)."""
    lengths = dict(zip(GOAL_SEARCH_LABELS_CM, GOAL_SEARCH_CHAIN_LENGTHS))
    if label_cm in lengths:
      return self.prey_distance(lengths[label_cm])
    return label_cm / 100


# Values of the first full grid for the fields whose default the calibration may move.
V1_PARAM_VALUES = {"v_max": 0.075, "camera_colour_noise": 0.01, "camera_distance_noise": 0.02,
                   "g_mp_last": 0.7}

