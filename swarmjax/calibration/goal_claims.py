"""The goal-search claims G1-G5: the thesis's best-cell success rates per strategy and prey
distance, its floor for moving at 180 cm and its ordering of the strategies, each an item with
its measured value, standard error and verdict (docs/calibration.md, "Goal search").

"Best" is the cell of highest success of those run; its binomial SE is that of the cell, and the
choice of the best biases it upwards. An item "about v" holds within max(0.10, 2 SE) of v, one
"at least v" at v - 2 SE or above; G4 holds where the lowest cell with P_expl->chain >= 0.01
reaches 0.70 - 2 SE; G5 at a distance where neither of its two steps is reversed by more than
2 SE of the difference.
"""

import math

import pandas as pd

from swarmjax.checks import require

# (claim, strategy, prey label cm, kind, thesis value): the thesis's reported best cells.
BEST_CELLS = (
    ("G1", "static", 180, "about", 0.95), ("G1", "static", 225, "about", 0.60),
    ("G1", "static", 270, "about", 0.34),
    ("G2", "aligning", 180, "at least", 0.90), ("G2", "aligning", 225, "about", 0.78),
    ("G2", "aligning", 270, "about", 0.56),
    ("G3", "moving", 180, "at least", 0.90), ("G3", "moving", 225, "at least", 0.95),
    ("G3", "moving", 270, "at least", 0.95), ("G3", "moving", 315, "about", 0.93),
    ("G3", "moving", 360, "about", 0.84), ("G3", "moving", 405, "about", 0.74),
)
FLOOR = ("G4", "moving", 180, 0.01, 0.70)  # claim, strategy, label, lowest P_expl->chain, floor
ORDERED = ("G5", ("moving", "aligning", "static"), (180, 225, 270))
ABOUT = 0.10
SIGMAS = 2.0


def goal_cells(trials: pd.DataFrame) -> pd.DataFrame:
  """Per (variant, strategy, prey label, pair): success rate, trials and binomial SE."""
  keys = ["variant", "strategy", "prey_distance_cm", "p_expl_chain", "p_chain_expl"]
  g = trials.groupby(keys)["success"]
  cells = pd.DataFrame({"success": g.mean(), "n": g.size()}).reset_index()
  return cells.assign(se=(cells.success * (1 - cells.success) / cells.n) ** 0.5)


def _best(cells, strategy, label):
  sub = cells[(cells.strategy == strategy) & (cells.prey_distance_cm == label)]
  require(len(sub), f"no goal-search cells for {strategy} at {label} cm")
  row = sub.loc[sub.success.idxmax()]
  return row.success, max(row.se, 0.5 / row.n), row


def score_goal(cells: pd.DataFrame) -> pd.DataFrame:
  """The items of G1-G5 for one variant's goal cells (goal_cells): claim, item, value, SE,
  thesis, detail, holds. An item whose cells were not run is listed as not testable."""
  rows = []

  def item(claim, name, thesis, test):
    try:
      value, se, detail, holds = test()
    except ValueError:
      value, se, detail, holds = math.nan, math.nan, "not testable: not run", False
    rows.append({"claim": claim, "item": name, "value": float(value), "se": float(se),
                 "thesis": thesis, "detail": detail, "holds": bool(holds)})

  for claim, strategy, label, kind, target in BEST_CELLS:
    def best(strategy=strategy, label=label, kind=kind, target=target):
      value, se, row = _best(cells, strategy, label)
      if kind == "about":
        holds = abs(value - target) <= max(ABOUT, SIGMAS * se)
      else:
        holds = value >= target - SIGMAS * se
      return value, se, (f"best cell P e->c {row.p_expl_chain:g}, P c->e "
                         f"{row.p_chain_expl:g}, {row.n} trials"), holds
    item(claim, f"{strategy} {label} cm", f"{kind} {target:.2f}", best)

  claim, strategy, label, lowest, floor = FLOOR

  def low():
    sub = cells[(cells.strategy == strategy) & (cells.prey_distance_cm == label)
                & (cells.p_expl_chain >= lowest)]
    require(len(sub), "not run")
    row = sub.loc[sub.success.idxmin()]
    se = max(row.se, 0.5 / row.n)
    detail = f"lowest cell P e->c {row.p_expl_chain:g}, P c->e {row.p_chain_expl:g} of {len(sub)}"
    return row.success, se, detail, row.success >= floor - SIGMAS * se
  item(claim, f"{strategy} {label} cm, every cell P e->c >= {lowest:g}", f">= {floor:.2f}", low)

  claim, order, labels = ORDERED
  for label in labels:
    def ordered(label=label):
      best = [_best(cells, s, label)[:2] for s in order]
      steps = [(a[0] - b[0], math.hypot(a[1], b[1])) for a, b in zip(best, best[1:])]
      return (min(d for d, _ in steps), max(se for _, se in steps),
              " >= ".join(f"{s} {v:.2f}" for s, (v, _) in zip(order, best)),
              all(d >= -SIGMAS * se for d, se in steps))
    item(claim, f"{label} cm", " >= ".join(order), ordered)
  return pd.DataFrame(rows)


def score_goal_all(trials: pd.DataFrame) -> pd.DataFrame:
  """score_goal() of every variant of goal-search trials, stacked with a ``variant`` column."""
  cells = goal_cells(trials)
  return pd.concat([score_goal(sub).assign(variant=name)
                    for name, sub in cells.groupby("variant", sort=False)], ignore_index=True)
