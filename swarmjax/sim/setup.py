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
  means no prey (chain formation). The prey sits on the positive x axis. The strategy does not
  shape the compiled program (it reaches it as data, swarmjax.sim.knobs): ``scene()`` is the part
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
    """Checks that the robots fit the placement disc and the prey lies clear of the nest; raises
    ValueError if not."""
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
             failure_rate: Optional[float] = None) -> str:
  """The name of a setup's table: ``chain_formation-moving-n10``, ``goal_search-static-d180``
  (a prey label of 247.5 cm reads ``d247p5``), with ``with_robots`` both where there is a
  prey (``group_size-moving-n20-d180``), and a ``failure_rate`` last
  (``robot_failures-moving-d180-f0p0005``; 1e-05 reads ``f1em05``)."""
  rate = "" if failure_rate is None else f"-f{failure_rate:g}".replace("e-", "em")
  if prey_label_cm is None:
    return f"{experiment}-{strategy}-n{n_robots}{rate}".replace(".", "p")
  robots = f"-n{n_robots}" if with_robots else ""
  return f"{experiment}-{strategy}{robots}-d{prey_label_cm:g}{rate}".replace(".", "p")

