"""The group-size experiment's figure: chain formation's number of chains and reach, and goal
search's success, against the number of robots, each estimate with its 95% interval."""

import numpy as np
import pandas as pd

from swarmjax.analysis.figures import STRATEGY_COLOURS, held_out_success
from swarmjax.analysis.heatmaps import _figure, _save, suptitle
from swarmjax.analysis.summary import Z95
from swarmjax.sim.model import STRATEGIES


def grid_means(trials: pd.DataFrame, column: str) -> pd.DataFrame:
  """Per (strategy, group size): the mean of ``column`` over every trial of the grid (each cell
  weighs its seeds alike) and the half-width of its 95% interval (1.96 SE over trials)."""
  g = trials.groupby(["strategy", "n_robots"])[column]
  out = pd.DataFrame({"mean": g.mean(), "half": Z95 * g.std(ddof=1) / np.sqrt(g.size())})
  return out.reset_index()


def held_out_by_size(trials: pd.DataFrame) -> pd.DataFrame:
  """Per (strategy, prey label, group size) of goal-search trials: success at the pair chosen
  on the even seeds, read on the odd ones, with its Wilson 95% interval."""
  rows = []
  for (strategy, label, n), sub in trials.groupby(["strategy", "prey_distance_cm", "n_robots"]):
    pair, _, (k, m, low, high) = held_out_success(sub)
    rows.append({"strategy": strategy, "prey_distance_cm": label, "n_robots": n,
                 "success": k / m if m else np.nan, "low": low, "high": high, "pair": pair})
  return pd.DataFrame(rows)


def group_size_figure(trials: pd.DataFrame, path):
  """Chain formation (no prey): chains and max distance against the group size, per strategy;
  goal search: held-out success against the group size, a panel per strategy and a curve per
  prey distance. Returns the figure where ``path`` is None."""
  chains = trials[trials["prey_distance_cm"].isna()]
  goal = trials[trials["prey_distance_cm"].notna()]
  strategies = [s for s in STRATEGIES if s in set(trials["strategy"])]
  panels = (2 if len(chains) else 0) + (len(strategies) if len(goal) else 0)
  fig, axes = _figure(max(panels, 1), min(3, max(panels, 1)), (3.6, 3.0))
  axes = iter(axes)
  sizes = sorted(trials["n_robots"].unique())
  for column, label in (("n_chains", "number of chains"), ("max_distance_m", "max distance (m)")):
    if not len(chains):
      break
    ax = next(axes)
    for s, rows in grid_means(chains, column).groupby("strategy", sort=False):
      ax.errorbar(rows["n_robots"], rows["mean"], yerr=rows["half"], marker="o", capsize=3,
                  color=STRATEGY_COLOURS[s], label=s)
    ax.set(xscale="log", xlabel="robots", ylabel=label, title=f"chain formation: {label}")
    ax.set_xticks(sizes, [str(n) for n in sizes])
    ax.minorticks_off()
    ax.legend(fontsize=7)
  if len(goal):
    held = held_out_by_size(goal)
    labels = sorted(held["prey_distance_cm"].unique())
    shades = dict(zip(labels, np.linspace(0.35, 1.0, len(labels))))
    for s in strategies:
      ax = next(axes)
      for label, rows in held[held.strategy == s].groupby("prey_distance_cm"):
        ax.errorbar(rows["n_robots"], rows["success"],
                    yerr=[rows["success"] - rows["low"], rows["high"] - rows["success"]],
                    marker="o", capsize=3, alpha=shades[label], color=STRATEGY_COLOURS[s],
                    label=f"prey {label:g} cm")
      ax.set(xscale="log", xlabel="robots", ylabel="success rate", ylim=(-0.02, 1.02),
             title=f"goal search, {s}: success")
      ax.set_xticks(sizes, [str(n) for n in sizes])
      ax.minorticks_off()
      ax.legend(fontsize=7)
  seeds = trials["seed"].nunique()
  suptitle(fig, "group size: chain formation and goal search against the number of robots",
           caption=f"chain formation: mean over every trial of the grid ({seeds} seeds a cell), "
           "bars 95% intervals; goal search: success at the cell chosen on the even seeds, "
           "read on the odd ones, bars Wilson 95% intervals")
  return _save(fig, path)
