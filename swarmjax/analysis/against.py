"""Figures against a setup axis (the group size, the failure rate, the obstacle count): chain
formation's number of chains and reach, and goal search's success, each estimate with its 95%
interval."""

import dataclasses

import numpy as np
import pandas as pd

from swarmjax.analysis.figures import STRATEGY_COLOURS, held_out_success
from swarmjax.analysis.heatmaps import _figure, _save, suptitle
from swarmjax.analysis.summary import Z95, wilson_interval
from swarmjax.sim.model import STRATEGIES


@dataclasses.dataclass(frozen=True)
class Axis:
  """A setup column to draw against: its label, scale (log, or symlog for one that holds 0) and
  the figure's title."""

  column: str
  label: str
  scale: str
  title: str
  tick: str = "{:g}"


AXES = {
    "n_robots": Axis("n_robots", "robots", "log",
                     "group size: chain formation and goal search against the number of robots"),
    "failure_rate": Axis("failure_rate", "robot failures per robot and second", "symlog",
                         "robot failures: chain formation and goal search against the failure "
                         "rate"),
    "n_obstacles": Axis("n_obstacles", "obstacles", "linear",
                        "obstacles: goal search against the number of obstacles"),
}


def grid_means(trials: pd.DataFrame, column: str, axis: str = "n_robots") -> pd.DataFrame:
  """Per (strategy, ``axis`` value): the mean of ``column`` over every trial of the grid (each
  cell weighs its seeds alike) and the half-width of its 95% interval (1.96 SE over trials)."""
  g = trials.groupby(["strategy", axis])[column]
  out = pd.DataFrame({"mean": g.mean(), "half": Z95 * g.std(ddof=1) / np.sqrt(g.size())})
  return out.reset_index()


def held_out_by(trials: pd.DataFrame, axis: str = "n_robots") -> pd.DataFrame:
  """Per (strategy, prey label, ``axis`` value) of goal-search trials: success at the pair
  chosen on the even seeds, read on the odd ones, with its Wilson 95% interval."""
  rows = []
  for (strategy, label, x), sub in trials.groupby(["strategy", "prey_distance_cm", axis]):
    pair, _, (k, m, low, high) = held_out_success(sub)
    rows.append({"strategy": strategy, "prey_distance_cm": label, axis: x,
                 "success": k / m if m else np.nan, "low": low, "high": high, "pair": pair})
  return pd.DataFrame(rows)


def against_figure(trials: pd.DataFrame, path, axis: str = "n_robots"):
  """Chain formation (no prey): chains and max distance against ``axis`` (an ``AXES`` key), per
  strategy; goal search: held-out success against it, a panel per strategy and a curve per prey
  distance. Returns the figure where ``path`` is None."""
  a = AXES[axis]
  chains = trials[trials["prey_distance_cm"].isna()]
  goal = trials[trials["prey_distance_cm"].notna()]
  strategies = [s for s in STRATEGIES if s in set(trials["strategy"])]
  panels = (2 if len(chains) else 0) + (len(strategies) if len(goal) else 0)
  fig, axes = _figure(max(panels, 1), min(3, max(panels, 1)), (3.6, 3.0))
  axes = iter(axes)
  values = sorted(trials[axis].unique())
  for column, label in (("n_chains", "number of chains"), ("max_distance_m", "max distance (m)")):
    if not len(chains):
      break
    ax = next(axes)
    for s, rows in grid_means(chains, column, axis).groupby("strategy", sort=False):
      ax.errorbar(rows[axis], rows["mean"], yerr=rows["half"], marker="o", capsize=3,
                  color=STRATEGY_COLOURS[s], label=s)
    ax.set(xlabel=a.label, ylabel=label, title=f"chain formation: {label}")
    _ticks(ax, values, a)
    ax.legend(fontsize=7)
  if len(goal):
    held = held_out_by(goal, axis)
    labels = sorted(held["prey_distance_cm"].unique())
    shades = dict(zip(labels, np.linspace(0.35, 1.0, len(labels)) if len(labels) > 1 else [1.0]))
    for s in strategies:
      ax = next(axes)
      for label, rows in held[held.strategy == s].groupby("prey_distance_cm"):
        ax.errorbar(rows[axis], rows["success"],
                    yerr=[rows["success"] - rows["low"], rows["high"] - rows["success"]],
                    marker="o", capsize=3, alpha=shades[label], color=STRATEGY_COLOURS[s],
                    label=f"prey {label:g} cm, chosen cell")
        trials_at = goal[(goal.strategy == s) & (goal.prey_distance_cm == label)]
        mean = grid_success(trials_at, axis)
        ax.errorbar(mean[axis], mean["success"],
                    yerr=[mean["success"] - mean["low"], mean["high"] - mean["success"]],
                    marker="s", ms=4, ls="--", capsize=2, alpha=shades[label],
                    color=STRATEGY_COLOURS[s], label=f"prey {label:g} cm, grid mean")
      ax.set(xlabel=a.label, ylabel="success rate", ylim=(-0.02, 1.02),
             title=f"goal search, {s}: success")
      _ticks(ax, values, a)
      ax.legend(fontsize=7)
  seeds = trials["seed"].nunique()
  parts = ([f"chain formation: mean over every trial of the grid ({seeds} seeds a cell), bars "
            "95% intervals"] if len(chains) else []) + (
      ["goal search: success at the cell chosen on the even seeds, read on the odd ones "
       "(solid), and over every trial of the grid (dashed), bars Wilson 95% intervals"]
      if len(goal) else [])
  suptitle(fig, a.title, caption="; ".join(parts))
  return _save(fig, path)


def grid_success(trials: pd.DataFrame, axis: str) -> pd.DataFrame:
  """Per ``axis`` value: the success rate over every trial of the grid and its Wilson 95%
  interval."""
  g = trials.groupby(axis)["success"].agg(["sum", "count"]).reset_index()
  low, high = wilson_interval(g["sum"], g["count"])
  return pd.DataFrame({axis: g[axis], "success": g["sum"] / g["count"], "low": low,
                       "high": high})


def _ticks(ax, values, a: Axis) -> None:
  """The axis's scale (symlog: linear below its smallest value above 0, so 0 has a place) and a
  tick at every value."""
  if a.scale == "symlog":
    positive = [v for v in values if v > 0]
    ax.set_xscale("symlog", linthresh=min(positive) if positive else 1.0, linscale=0.5)
  else:
    ax.set_xscale(a.scale)
  ax.set_xticks(values, [a.tick.format(v) for v in values], rotation=0)
  ax.minorticks_off()
  ax.margins(x=0.06)
