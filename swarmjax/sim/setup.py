"""One experimental setup (``Setup``: robots, strategy, prey) and the names of setups' tables."""

import dataclasses
import math
from typing import Optional

from swarmjax.checks import require
from swarmjax.sim.model import STRATEGIES
from swarmjax.sim.params import Params

# The most of the placement disc's free annulus the robots may cover (random sequential placement
# jams near 55%); the thesis's 10 robots within 0.5 m cover 16% (params.THESIS_PLACEMENT_COVER).
MAX_PLACEMENT_COVER = 0.35


@dataclasses.dataclass(frozen=True)
class Setup:
  """One experimental setup: robot count, chain strategy and prey.

  ``prey_distance`` is measured from the nest's edge to the prey's edge, in metres; ``None``
  means no prey (chain formation). The prey sits on the positive x axis. ``n_obstacles``: the
  static obstacles each trial draws (swarmjax.sim.arena; 0: the thesis's empty plane);
  ``dynamic_prey``: one prey after another at the prey distance and drawn bearings
  (swarmjax.sim.prey) instead of the thesis's fixed prey. The
  strategy does not shape the compiled program (it reaches it as data, swarmjax.sim.knobs):
  ``scene()`` is the part that does, and ``strategy=None`` stands for a scene whose trials
  choose their own.
  """

  n_robots: int
  strategy: Optional[str]
  prey_distance: Optional[float] = None
  n_obstacles: int = 0  # static obstacles, drawn per seed (swarmjax.sim.arena)
  dynamic_prey: bool = False  # prey that comes and goes (swarmjax.sim.prey)

  def __post_init__(self):
    require(isinstance(self.n_robots, int) and not isinstance(self.n_robots, bool)
             and self.n_robots >= 1, f"n_robots must be an int >= 1, got {self.n_robots!r}")
    require(isinstance(self.n_obstacles, int) and not isinstance(self.n_obstacles, bool)
            and self.n_obstacles >= 0,
            f"n_obstacles must be an int >= 0, got {self.n_obstacles!r}")
    require(not self.dynamic_prey or self.has_prey,
            "dynamic_prey needs a prey distance (the prey's distance from the nest)")
    require(self.strategy is None or self.strategy in STRATEGIES,
             f"unknown strategy {self.strategy!r}; choose one of {', '.join(STRATEGIES)}")
    if self.prey_distance is not None:
      require(math.isfinite(self.prey_distance) and self.prey_distance > 0,
               "prey_distance (nest edge to prey edge) must be > 0: a prey inside or touching "
               f"the nest is not a goal; got {self.prey_distance}")

  @property
  def has_prey(self) -> bool:
    return self.prey_distance is not None

  def prey_centre(self, params: Params) -> Optional[tuple]:
    """(x, y) of the prey's centre on the positive x axis (None without a prey): its distance
    from the nest's rim to its own, or between the centres (``Params.prey_distance_between``)."""
    if not self.has_prey:
      return None
    if params.prey_distance_between == "centres":
      return (self.prey_distance, 0.0)
    return (params.r_nest + self.prey_distance + params.r_prey, 0.0)

  def scene(self) -> "Setup":
    """What one compiled program simulates: the robots and the prey, any strategy."""
    return dataclasses.replace(self, strategy=None)

  def check(self, params: Params) -> None:
    """Checks that the robots fit the placement disc, the prey lies clear of the nest and the
    arena and obstacles leave room (``arena.check``); raises ValueError if not."""
    if self.n_obstacles or params.arena != "none":
      from swarmjax.sim import arena  # noqa: PLC0415  (it needs jax, which --help never starts)
      arena.check(self.n_robots, self.n_obstacles, self.prey_centre(params), params)
    if self.has_prey and params.prey_distance_between == "centres":
      require(self.prey_distance > params.r_nest + params.r_prey,
              f"a prey {self.prey_distance} m from the nest's centre to its own overlaps the nest "
              f"(r_nest + r_prey = {params.r_nest + params.r_prey} m)")
    radius = params.placement_radius(self.n_robots)
    free_area = math.pi * (radius**2 - (params.r_nest + params.r_sbot)**2)
    robot_area = self.n_robots * math.pi * params.r_sbot**2
    # Random sequential placement jams near 55% cover; stay well below it.
    disc = (f"r_init={params.r_init} m" if radius == params.r_init else
            f"{radius:.3f} m (r_init={params.r_init} m, r_init_rule={params.r_init_rule!r})")
    require(robot_area <= MAX_PLACEMENT_COVER * free_area,
             f"{self.n_robots} robots of radius {params.r_sbot} m do not fit at random within "
             f"{disc} of the nest (cover {robot_area / free_area:.0%} > "
             f"{MAX_PLACEMENT_COVER:.0%}); raise r_init"
             + (" or set r_init_rule='scaled'" if params.r_init_rule == "fixed" else ""))


def setup_id(experiment: str, strategy: str, n_robots: int,
             prey_label_cm: Optional[float] = None, with_robots: bool = False,
             failure_rate: Optional[float] = None, n_obstacles: Optional[int] = None) -> str:
  """The name of a setup's table: ``chain_formation-moving-n10``, ``goal_search-static-d180``
  (a prey label of 247.5 cm reads ``d247p5``), with ``with_robots`` both where there is a
  prey (``group_size-moving-n20-d180``), and a ``failure_rate`` last
  (``robot_failures-moving-d180-f0p0005``; 1e-05 reads ``f1em05``) or an obstacle count
  (``obstacles-moving-d180-o20``) last."""
  rate = "" if failure_rate is None else f"-f{failure_rate:g}".replace("e-", "em")
  rate += "" if n_obstacles is None else f"-o{n_obstacles}"
  if prey_label_cm is None:
    return f"{experiment}-{strategy}-n{n_robots}{rate}".replace(".", "p")
  robots = f"-n{n_robots}" if with_robots else ""
  return f"{experiment}-{strategy}{robots}-d{prey_label_cm:g}{rate}".replace(".", "p")

