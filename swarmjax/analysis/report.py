"""Figures of a sweep folder, from its tables alone: per setup and metric, heatmaps of the mean
and standard deviation over seeds on the probability grid (log axes), an overview figure per
experiment, goal search against the prey distance, a table of each setup's best pair, and a
markdown index (report.md)."""

import os

import numpy as np
import pandas as pd

from swarmjax.analysis.summary import summarize
from swarmjax.runs.design import EXPERIMENTS
from swarmjax.runs.storage import read_trials, recorded_metadata, write_csv, write_text
from swarmjax.sim.model import STRATEGIES

RATE_RANGES = ((0.0, 1.0), (0.0, 0.5))  # colour ranges of a rate's mean and sd


def grid_stats(trials: pd.DataFrame, metric: str):
  """(p_ec values, p_ce values, mean (n_ec, n_ce), sd) over seeds, NaN trials left out."""
  good = trials[~trials["nan"].astype(bool)]
  values = good.assign(value=good[metric].astype(float))
  stats = values.groupby(["p_expl_chain", "p_chain_expl"])["value"].agg(["mean", "std"])
  p_ec = np.sort(trials["p_expl_chain"].unique())
  p_ce = np.sort(trials["p_chain_expl"].unique())
  index = pd.MultiIndex.from_product([p_ec, p_ce])
  stats = stats.reindex(index)
  shape = (len(p_ec), len(p_ce))
  return p_ec, p_ce, stats["mean"].to_numpy().reshape(shape), stats["std"].to_numpy().reshape(shape)


def log_edges(values):
  """Cell edges for log-spaced (not necessarily evenly) grid values."""
  v = np.log10(np.asarray(values, float))
  if len(v) == 1:
    return 10 ** np.array([v[0] - 0.5, v[0] + 0.5])
  mid = (v[1:] + v[:-1]) / 2
  return 10 ** np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def heatmap(ax, p_ec, p_ce, values, title, vmin=None, vmax=None, fmt="{:.2g}"):
  """x: P_chain->expl, y: P_expl->chain, both log."""
  mesh = ax.pcolormesh(log_edges(p_ce), log_edges(p_ec), values, cmap="viridis", vmin=vmin,
                       vmax=vmax, shading="flat")
  ax.set_xscale("log")
  ax.set_yscale("log")
  ax.set_xticks(p_ce, [f"{v:g}" for v in p_ce], rotation=90)
  ax.set_yticks(p_ec, [f"{v:g}" for v in p_ec])
  ax.minorticks_off()
  ax.set_xlabel("P chain->expl", fontsize=8)
  ax.set_ylabel("P expl->chain", fontsize=8)
  ax.set_title(title, fontsize=9)
  ax.tick_params(labelsize=7)
  if values.size <= 100:
    finite = values[np.isfinite(values)]
    lo, hi = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
    for i, y in enumerate(p_ec):
      for j, x in enumerate(p_ce):
        if np.isfinite(values[i, j]):
          light = hi > lo and (values[i, j] - lo) / (hi - lo) < 0.5
          ax.text(x, y, fmt.format(values[i, j]), ha="center", va="center", fontsize=5.5,
                  color="white" if light else "black")
  return mesh


def setup_figure(trials, setup_id, metric, label, path, scale=(None, None)):
  """Mean (and sd) heatmaps of one setup; ``scale``: the (mean, sd) upper ends shared by every
  setup of the folder, so that one colour means one value across its figures."""
  import matplotlib.pyplot as plt
  p_ec, p_ce, mean, sd = grid_stats(trials, metric)
  # A 0/1 measure's sd follows from its mean: only the rate is drawn, on a fixed 0-1 scale.
  panels = [(mean, "mean", RATE_RANGES[0] if metric == "success" else (0.0, scale[0] or None))]
  if metric != "success":
    panels.append((sd, "standard deviation", (0.0, scale[1] or None)))
  fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 4.3), squeeze=False,
                           layout="constrained")
  for ax, (values, what, (lo, hi)) in zip(axes[0], panels):
    mesh = heatmap(ax, p_ec, p_ce, values, f"{what}", lo, hi)
    finite = values[np.isfinite(values)]
    if metric == "success" or (finite.size and finite.max() > finite.min()):
      fig.colorbar(mesh, ax=ax, shrink=0.85)  # none for a constant panel
  n_seeds = trials.groupby(["p_expl_chain", "p_chain_expl"]).size().min()
  fig.suptitle(f"{setup_id}: {label} ({n_seeds} seeds per cell)", fontsize=10)
  fig.savefig(path, dpi=100)
  plt.close(fig)


def overview_figure(trials, experiment, metric, label, path):
  """Means of one metric for every setup of an experiment: rows strategies, columns setups."""
  import matplotlib.pyplot as plt
  sub = trials[trials["experiment"] == experiment]
  strategies = [s for s in STRATEGIES if s in set(sub["strategy"])]
  column = EXPERIMENTS[experiment].axis
  columns = sorted(sub[column].unique())
  stats = {}
  for s in strategies:
    for c in columns:
      cell = sub[(sub["strategy"] == s) & (sub[column] == c)]
      if len(cell):
        stats[s, c] = grid_stats(cell, metric)
  finite = [v[2][np.isfinite(v[2])] for v in stats.values()]
  finite = np.concatenate(finite) if finite else np.array([0.0])
  vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0, 1)
  if metric == "success":
    vmin, vmax = RATE_RANGES[0]
  fig, axes = plt.subplots(len(strategies), len(columns), squeeze=False,
                           figsize=(3.3 * len(columns) + 0.8, 3.0 * len(strategies)),
                           layout="constrained")
  mesh = None
  for i, s in enumerate(strategies):
    for j, c in enumerate(columns):
      ax = axes[i][j]
      if (s, c) not in stats:
        ax.axis("off")
        continue
      p_ec, p_ce, mean, _ = stats[s, c]
      name = EXPERIMENTS[experiment].axis_title.format(c)
      mesh = heatmap(ax, p_ec, p_ce, mean, f"{s}, {name}", vmin, vmax)
  if mesh is not None:
    fig.colorbar(mesh, ax=axes, shrink=0.8, label=label)
  fig.suptitle(f"{experiment.replace('_', ' ')}: mean {label}", fontsize=11)
  fig.savefig(path, dpi=90)
  plt.close(fig)


def best_pairs(summary: pd.DataFrame, experiment: str) -> pd.DataFrame:
  """One row per setup of ``experiment``: its best pair by the experiment's ``best_by``
  (summary.csv rows)."""
  sub = summary[summary["experiment"] == experiment]
  keys, ascending = zip(*EXPERIMENTS[experiment].best_by)
  ranked = sub.sort_values(list(keys), ascending=list(ascending), kind="stable")
  return ranked.groupby("setup_id", sort=True).head(1).sort_values("setup_id")


def best_pairs_markdown(summary: pd.DataFrame, experiment: str) -> list:
  """Markdown table lines of ``best_pairs``."""
  rows = best_pairs(summary, experiment)
  columns = EXPERIMENTS[experiment].best_table
  lines = ["| setup | P expl->chain | P chain->expl | "
           + " | ".join(header for header, _ in columns) + " |",
           "| --- | ---: | ---: |" + " ---: |" * len(columns)]
  for r in rows.itertuples():
    lines.append(f"| {r.setup_id} | {r.p_expl_chain:g} | {r.p_chain_expl:g} | "
                 + " | ".join(form.format(r=r) for _, form in columns) + " |")
  return lines


def split_half_best(trials: pd.DataFrame) -> tuple:
  """(pair, its success on the other half) of a goal-search setup's trials: the pair with the
  highest success rate on the even seeds, reported on the odd ones, so that the maximum over the
  grid does not inflate the rate it reports."""
  even = trials[trials["seed"] % 2 == 0]
  pair = even.groupby(["p_expl_chain", "p_chain_expl"])["success"].mean().idxmax()
  odd = trials[(trials["seed"] % 2 == 1) & (trials["p_expl_chain"] == pair[0])
               & (trials["p_chain_expl"] == pair[1])]
  return pair, odd


def held_out_success(trials: pd.DataFrame) -> tuple:
  """split_half_best's (pair, odd-seed trials) and, of those trials, (successes, count, the 95%
  interval's low and high ends)."""
  from swarmjax.analysis.summary import wilson_interval
  pair, held_out = split_half_best(trials)
  k, n = int(held_out["success"].sum()), len(held_out)
  low, high = wilson_interval(k, n)
  return pair, held_out, (k, n, float(low), float(high))


def distance_figure(sub: pd.DataFrame, path: str) -> None:
  """Goal search against the prey distance, one line per strategy, at each distance's best pair
  chosen on the even seeds and measured on the odd ones (so the maximum over 100 cells does not
  bias it): success rate with its 95% interval, and the median completion time of the trials
  that succeeded."""
  import matplotlib.pyplot as plt
  fig, axes = plt.subplots(1, 2, figsize=(10, 3.9), layout="constrained")
  for colour, strategy in zip(("tab:blue", "tab:orange", "tab:green"), STRATEGIES):
    rows = sub[sub["strategy"] == strategy]
    if rows.empty:
      continue
    x, rate, low, high, median = [], [], [], [], []
    for distance, setup in rows.groupby("prey_distance_cm"):
      _, held_out, (k, n, lo, hi) = held_out_success(setup)
      x.append(distance)
      rate.append(k / n)
      low.append(k / n - lo)
      high.append(hi - k / n)
      won = held_out.loc[held_out["success"].astype(bool), "completion_time_s"]
      median.append(float(won.median()) if len(won) else np.nan)
    axes[0].errorbar(x, rate, yerr=[low, high], color=colour, marker="o", capsize=3,
                     label=strategy)
    axes[1].plot(x, median, color=colour, marker="o", label=strategy)
  axes[0].set_ylim(-0.02, 1.02)
  axes[1].set_ylim(bottom=0)
  axes[0].set_ylabel("success rate (95% interval)")
  axes[1].set_ylabel("median completion time of the successes (s)")
  for ax in axes:
    ax.set_xlabel("prey distance label (cm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
  fig.suptitle("goal search, 10 robots: at each distance's best pair, chosen on the even seeds "
               "and measured on the odd ones", fontsize=9)
  fig.savefig(path, dpi=100)
  plt.close(fig)


def success_over_time_figure(sub: pd.DataFrame, path: str) -> None:
  """Fraction of trials that have reached the prey by time t, per strategy (colour) and prey
  distance (panel), at the best pair chosen on the even seeds, over the odd seeds."""
  import matplotlib.pyplot as plt
  distances = sorted(sub["prey_distance_cm"].unique())
  fig, axes = plt.subplots(1, len(distances), figsize=(2.6 * len(distances) + 0.6, 3.0),
                           squeeze=False, sharey=True, layout="constrained")
  horizon = float(sub["completion_time_s"].max()) if len(sub) else 1.0
  for ax, distance in zip(axes[0], distances):
    for colour, strategy in zip(("tab:blue", "tab:orange", "tab:green"), STRATEGIES):
      setup = sub[(sub["strategy"] == strategy) & (sub["prey_distance_cm"] == distance)]
      if setup.empty:
        continue
      pair, held_out = split_half_best(setup)
      times = np.sort(held_out.loc[held_out["success"].astype(bool), "completion_time_s"])
      t = np.concatenate([[0.0], times, [horizon]])
      share = np.concatenate([[0.0], np.arange(1, len(times) + 1), [len(times)]]) / len(held_out)
      ax.step(t, share, where="post", color=colour,
              label=f"{strategy} ({pair[0]:g}, {pair[1]:g})")
    ax.set_title(f"prey {distance:g} cm", fontsize=9)
    ax.set_xlabel("time (s)", fontsize=8)
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, title="(P e->c, P c->e)", title_fontsize=6)
  axes[0][0].set_ylabel("share of trials that found the prey")
  fig.suptitle("goal search: success over time at each strategy's best pair (chosen on the even "
               "seeds, drawn from the odd ones)", fontsize=9)
  fig.savefig(path, dpi=100)
  plt.close(fig)


# Extra figures an experiment may name (Experiment.figures): drawing function of its trials,
# file name suffix, caption.
FIGURES = {
    "distance": (distance_figure, "distance", "against the prey distance"),
    "over_time": (success_over_time_figure, "over-time", "success over time"),
}


def held_out_markdown(sub: pd.DataFrame) -> list:
  """Per goal-search setup: the pair chosen on the even seeds, its success on the odd ones with
  the 95% interval (the rate the distance figure draws), the same pair over every seed, the
  best cell over every seed (biased upwards) and the grid mean."""
  lines = ["Success at the pair chosen on the even seeds, measured on the odd ones (an honest "
           "estimate of the best pair's rate), beside the largest cell over all seeds (biased "
           "upwards) and the grid mean.", "",
           "| setup | pair (P expl->chain, P chain->expl) | held out (95% interval) | that pair, "
           "all seeds | best cell | grid mean |", "| --- | ---: | ---: | ---: | ---: | ---: |"]
  order = sub[["strategy", "prey_distance_cm", "setup_id"]].drop_duplicates().sort_values(
      ["strategy", "prey_distance_cm"])
  for setup_id in order["setup_id"]:
    setup = sub[sub["setup_id"] == setup_id]
    pair, _, (k, n, low, high) = held_out_success(setup)
    cells = setup.groupby(["p_expl_chain", "p_chain_expl"])["success"].mean()
    lines.append(f"| {setup_id} | {pair[0]:g}, {pair[1]:g} | {k / n:.2f} ({low:.2f}-{high:.2f}) "
                 f"| {cells[pair]:.2f} | {cells.max():.2f} | {cells.mean():.3f} |")
  return lines


TABLES = {"held_out": held_out_markdown}


def _shared_scale(trials: pd.DataFrame, metric: str) -> tuple:
  """(largest cell mean, largest cell sd) of ``metric`` over every setup of ``trials``."""
  means, sds = zip(*(grid_stats(t, metric)[2:] for _, t in trials.groupby("setup_id")))
  top = lambda arrays: float(np.nanmax([np.nanmax(a) for a in arrays]))  # noqa: E731
  return top(means), top(sds)


def write_report(out_dir: str) -> str:
  """Writes figures/ and report.md into a sweep folder; returns the index's path."""
  import matplotlib
  matplotlib.use("Agg")
  trials = read_trials(out_dir)
  summary = summarize(trials)
  summary_path = os.path.join(out_dir, "summary.csv")
  if not os.path.exists(summary_path):  # rebuilt from the tables with the sweep's own record
    recorded = recorded_metadata(out_dir)
    if recorded is not None:
      write_csv(summary, summary_path, recorded)
  fig_dir = os.path.join(out_dir, "figures")
  os.makedirs(fig_dir, exist_ok=True)
  lines = ["# swarmjax sweep report", "",
           f"{len(trials)} trials in {trials['setup_id'].nunique()} setups; "
           f"{int(trials['nan'].sum())} NaN trials left out. Axes: P expl->chain (rows), "
           "P chain->expl (columns), log scale; each cell averages the seeds of one pair.", ""]
  for experiment, record in EXPERIMENTS.items():
    metrics = record.measures
    sub = trials[trials["experiment"] == experiment]
    if sub.empty:
      continue
    lines += [f"## {experiment.replace('_', ' ')}", ""]
    for metric, label in metrics:
      name = f"overview-{experiment}-{metric}.png"
      overview_figure(sub, experiment, metric, label, os.path.join(fig_dir, name))
      lines.append(f"![{experiment} {metric}](figures/{name})")
    for figure in record.figures:
      draw, suffix, caption = FIGURES[figure]
      name = f"{experiment}-{suffix}.png"
      draw(sub, os.path.join(fig_dir, name))
      lines.append(f"![{experiment.replace('_', ' ')} {caption}](figures/{name})")
    lines += ["", "Best pair of each setup (by "
              f"{', then '.join(k for k, _ in record.best_by)}; mean +- sd over seeds). "
              "Being the largest of the grid's cells, these values are biased upwards; the "
              "figures above choose the pair on the even seeds and report the odd ones.", ""]
    lines += best_pairs_markdown(summary, experiment)
    lines.append("")
    for table in record.tables:
      lines += TABLES[table](sub) + [""]
    scales = {metric: _shared_scale(sub, metric) for metric, _ in metrics}
    for setup_id in sorted(sub["setup_id"].unique()):
      lines.append(f"### {setup_id}")
      for metric, label in metrics:
        name = f"{setup_id}-{metric}.png"
        setup_figure(sub[sub["setup_id"] == setup_id], setup_id, metric, label,
                     os.path.join(fig_dir, name), scales[metric])
        lines.append(f"- [{label}](figures/{name})")
      lines.append("")
  path = os.path.join(out_dir, "report.md")
  write_text("\n".join(lines), path)
  return path
