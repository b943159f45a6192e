"""A pile-up: robots in a line, 1 cm apart, all driving at full speed into the nest. How deep do
bodies meet under each physics setting, and is one Newton iteration converged there?

    python benchmarks/scene_pileup.py --robots 5 8 --seconds 6 [--param v_max=0.15]

Prints, per setting and line length, the deepest overlap of any pair at any substep and the
pair that made it (0 is the robot next to the nest). A setting is converged where its row
matches the row with four iterations and four line-search steps. The substeps are MJX's own
(``mjx.step``), which the default diagonal step reproduces to 1e-5 m (tests/test_world.py).
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from mujoco import mjx  # noqa: E402

from swarmjax import world  # noqa: E402
from swarmjax.cli import parse_overrides  # noqa: E402
from swarmjax.config import Params, Physics, Setup  # noqa: E402

T_CONTROL = Params().t_control


def setting(substeps: int, iterations: int, margin_mm: float, ls_iterations: int = 1) -> tuple:
  """(label, physics): one setting, every field the scene turns on named, so that a moved
  default changes no row (the defaults moved from 5 substeps, one iteration and no margin to 4,
  two and 3 mm); "(default)" marks the row that is today's default."""
  physics = Physics(substeps=substeps, timestep=T_CONTROL / substeps,
                    solver_iterations=iterations, ls_iterations=ls_iterations,
                    contact_margin=margin_mm / 1000)
  solver = ("4+4 iterations" if (iterations, ls_iterations) == (4, 4)
            else f"{iterations} iteration{'s' * (iterations > 1)}")
  label = (f"{substeps} substeps, {solver}, "
           + (f"margin {margin_mm:g} mm" if margin_mm else "no margin")
           + (f", {ls_iterations} line-search steps" if ls_iterations not in (1, iterations)
              else "")
           + (" (default)" if physics == Physics() else ""))
  return label, physics


# Each a record: add one to measure another setting.
SETTINGS = tuple(setting(*record) for record in (
    (5, 2, 2), (5, 3, 2), (5, 4, 2, 4), (5, 1, 2), (5, 2, 0), (5, 4, 0, 4), (5, 1, 0),
    (6, 2, 0), (6, 1, 0), (7, 1, 0),
    (4, 1, 0), (4, 4, 0, 4), (4, 1, 2), (4, 4, 2, 4), (4, 2, 3), (4, 2, 4), (4, 4, 4, 4),
    (3, 1, 0), (3, 2, 0), (3, 1, 3), (3, 1, 3, 2), (3, 2, 3), (3, 4, 3, 4)))


def line_into_nest(n: int, params: Params, spacing: float = 0.01) -> np.ndarray:
  """(n, 3) poses: a line on the +y axis facing the nest, the first 2 cm from its edge."""
  y0 = params.r_nest + params.r_sbot + 0.02
  return np.array([[0.0, y0 + i * (2 * params.r_sbot + spacing), -np.pi / 2]
                   for i in range(n)], np.float32)


def pileup(n: int, params: Params, physics: Physics, seconds: float):
  """(substeps, pairs) gaps of every candidate pair, and the pairs' robot indices (nest: n)."""
  _, m = world.build_model(Setup(n, "static"), params, physics)
  pairs = world.contact_pairs(m.model)

  @jax.jit
  def run(data):
    def substep(d, _):
      d = mjx.step(m.model, d)
      return d, world.pair_gaps(m.model, d, pairs)
    steps = int(round(seconds / params.t_control)) * physics.substeps
    with jax.default_matmul_precision(physics.matmul_precision):  # as world.physics_step
      return jax.lax.scan(substep, data, None, length=steps)[1]

  data = world.initial_data(m, jnp.asarray(line_into_nest(n, params)))
  data = data.replace(ctrl=world.drive_command(jnp.ones((n, 2)), params).astype(data.ctrl.dtype))
  body = np.asarray(m.model.geom_bodyid)  # 0 for the world (nest), i + 1 for robot i
  return np.asarray(run(data)), np.where(body[pairs] == 0, n, body[pairs] - 1)


def main() -> None:
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                               formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  ap.add_argument("--robots", type=int, nargs="+", default=[5, 8], help="line lengths")
  ap.add_argument("--seconds", type=float, default=6.0)
  ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                  help="a Params override for every setting, e.g. v_max=0.15")
  ap.add_argument("--match", default="", help="only the settings whose label contains this")
  args = ap.parse_args()
  params = Params(**parse_overrides(args.param, Params, "param"))
  print(params if args.param else "default Params")
  print(f"{'setting':58s}" + "".join(f"{f'{n} robots: mm, pair':>24s}" for n in args.robots))
  for label, physics in (s for s in SETTINGS if args.match in s[0]):
    cells = []
    for n in args.robots:
      gaps, bodies = pileup(n, params, physics, args.seconds)
      t, k = np.unravel_index(np.argmin(gaps), gaps.shape)
      a, b = sorted(bodies[k])  # the nest (n) second
      cells.append(f"{-1e3 * gaps[t, k]:8.2f}  {a}-{'nest' if b == n else b}")
    print(f"{label:58s}" + "".join(f"{c:>24s}" for c in cells), flush=True)


if __name__ == "__main__":
  main()
