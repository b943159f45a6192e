"""Figures of a sweep folder, from its tables alone: per setup and measure, heatmaps on the
probability grid (log axes) whose cells carry their mean and the half-width of its 95% interval,
an overview per experiment, goal search against the prey distance, the share of trials not yet
successful over time (Kaplan-Meier) at each setup's chosen pair, a table of each setup's best pair,
and a markdown index (report.md).

Completion time is censored: a trial that never reaches the prey records the horizon. It is
therefore never averaged; it is shown as a survival curve S(t), the share of trials not yet
successful at time t, and as its median, the earliest time at which S(t) <= 1/2 (at least half of
the trials have succeeded), "> horizon" where fewer than half succeed. No trial is censored before
the horizon, so the Kaplan-Meier estimate is the plain share of trials still without success; its
95% band is the Wilson interval of that share, and the median's 95% interval is the set of times
at which that band holds 1/2 (Brookmeyer and Crowley's construction)."""


import functools
import os
import re

import numpy as np
import pandas as pd

from swarmjax.analysis.against import against_figure
from swarmjax.analysis.figures import (
  _shared_scale,
  distance_figure,
  held_out_success,
  overview_figures,
  setup_figure,
  success_over_time_figure,
  survival_figure,
  why_figure,
)
from swarmjax.analysis.summary import summarize
from swarmjax.analysis.survival import (
  TIME_METRIC,
  Survival,
  format_time,
  horizon_of,
  median_interval,
  median_time,
  trial_survival,
)
from swarmjax.runs.design import EXPERIMENTS
from swarmjax.runs.storage import read_trials, recorded_metadata, write_csv, write_text


def best_pairs(summary: pd.DataFrame, experiment: str) -> pd.DataFrame:
  """One row per setup of ``experiment``: its best pair by the experiment's ``best_by``
  (summary.csv rows)."""
  sub = summary[summary["experiment"] == experiment]
  keys, ascending = zip(*EXPERIMENTS[experiment].best_by)
  ranked = sub.sort_values(list(keys), ascending=list(ascending), kind="stable")
  return ranked.groupby("setup_id", sort=True).head(1).sort_values("setup_id")


def best_pairs_markdown(summary: pd.DataFrame, experiment: str, trials=None) -> list:
  """Markdown table lines of ``best_pairs``. Where ``trials`` are given, a column of the
  completion time (whose mean averages the censored horizon as if it were a time) becomes the
  cell's median completion time with its 95% interval."""
  rows = best_pairs(summary, experiment)
  columns = list(EXPERIMENTS[experiment].best_table)
  median_columns = [i for i, (_, form) in enumerate(columns) if TIME_METRIC in form]
  horizon = None
  if trials is not None and median_columns:
    sub = trials[trials["experiment"] == experiment]
    horizon = horizon_of(sub)
    for i in median_columns:
      columns[i] = ("median completion time (95% interval)", None)
  lines = ["| setup | P expl->chain | P chain->expl | "
           + " | ".join(header for header, _ in columns) + " |",
           "| --- | ---: | ---: |" + " ---: |" * len(columns)]
  for r in rows.itertuples():
    cells = []
    for _, form in columns:
      if form is not None:
        cells.append(_formatted(form, r))
        continue
      cell = sub[(sub["setup_id"] == r.setup_id) & (sub["p_expl_chain"] == r.p_expl_chain)
                 & (sub["p_chain_expl"] == r.p_chain_expl)]
      cells.append(median_markdown(trial_survival(cell, horizon)))
    lines.append(f"| {r.setup_id} | {r.p_expl_chain:g} | {r.p_chain_expl:g} | "
                 + " | ".join(cells) + " |")
  return lines


def _formatted(form: str, row) -> str:
  """``form`` filled from ``row``; "-" where a value it names is missing (the success of a
  setup without a prey, whose best pair the experiment's next key chose)."""
  names = re.findall(r"\{r\.(\w+)", form)
  return "-" if any(pd.isna(getattr(row, name)) for name in names) else form.format(r=row)


def median_markdown(curve: Survival) -> str:
  """"420 s (310-560)", "> 1,000 s" where not reached."""
  m, (lo, hi) = median_time(curve), median_interval(curve)
  if not np.isfinite(m):
    return format_time(m, curve.horizon)
  high = f"{hi:,.0f}" if np.isfinite(hi) else f"> {curve.horizon:,.0f}"
  return f"{m:,.0f} s ({lo:,.0f}-{high})"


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


# Extra figures an experiment may name (Experiment.figures): (drawing function of its trials,
# file name suffix, caption) each.
FIGURES = {
    "distance": [(distance_figure, "distance", "against the prey distance")],
    "over_time": [(success_over_time_figure, "over-time", "success over time"),
                  (survival_figure, "survival",
                   "share of trials not yet successful over time (Kaplan-Meier)")],
    "why": [(why_figure, "why", "how the trials end: found, pointed elsewhere, bent or short")],
    "group_size": [(functools.partial(against_figure, axis="n_robots"), "robots",
                    "against the number of robots")],
    "failures": [(functools.partial(against_figure, axis="failure_rate"), "failures",
                  "against the failure rate")],
    "obstacles": [(functools.partial(against_figure, axis="n_obstacles"), "obstacles",
                   "against the number of obstacles")],
}


def write_report(out_dir: str) -> str:
  """Writes figures/ and report.md into a sweep folder; returns the index's path. Overview
  figures of an earlier report that this one no longer draws (one split per strategy) are
  removed."""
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
  drawn = []
  lines = ["# swarmjax sweep report", "",
           f"{len(trials)} trials in {trials['setup_id'].nunique()} setups; "
           f"{int(trials['nan'].sum())} NaN trials left out. Heatmap axes: P expl->chain (rows), "
           "P chain->expl (columns), one even cell per (log-spaced) grid value; each cell "
           "summarises the seeds of one pair and carries its 95% interval (a rate: ± half the "
           "width of its Wilson interval; a mean: ± 1.96 standard errors). A panel whose cells "
           "all hold one value is left out and named in its figure's title.", "",
           "Completion time is censored (a trial that never finds the prey records the horizon), "
           "so it is never averaged: figures show the share of trials not yet successful over "
           "time, S(t) (Kaplan-Meier; no trial is censored before the horizon, so S(t) is the "
           "share without a success at or before t, with its 95% Wilson band), and its median, "
           "the earliest time at which S(t) <= 1/2, with the 95% interval of the times at which "
           "the band holds 1/2; \"> horizon\" where fewer than half the trials succeed.", ""]
  for experiment, record in EXPERIMENTS.items():
    metrics = record.measures
    sub = trials[trials["experiment"] == experiment]
    if sub.empty:
      continue
    lines += [f"## {experiment.replace('_', ' ')}", ""]
    for metric, label in metrics if record.maps else ():
      for name in overview_figures(sub, experiment, metric, label, fig_dir):
        drawn.append(name)
        lines.append(f"![{experiment} {metric}](figures/{name})")
    for figure in record.figures:
      for draw, suffix, caption in FIGURES[figure]:
        name = f"{experiment}-{suffix}.png"
        if draw(sub, os.path.join(fig_dir, name)) is False:  # its columns predate the table
          continue
        drawn.append(name)
        lines.append(f"![{experiment.replace('_', ' ')} {caption}](figures/{name})")
    has_time = any(metric == TIME_METRIC for metric, _ in metrics)
    lines += ["", "Best pair of each setup (by "
              f"{', then '.join(k for k, _ in record.best_by)}; mean +- sd over seeds"
              + ("; completion_time_s_mean, the mean of the recorded times (the horizon for a "
                 "trial without success: the area under S(t) up to the horizon), only breaks "
                 "ties, and the table gives the cell's median completion time with its 95% "
                 "interval" if has_time else "")
              + "). Being the largest of the grid's cells, these values are biased upwards"
              + ("; the figures above choose the pair on the even seeds and report the odd ones"
                 if record.tables else "") + ".", ""]
    lines += best_pairs_markdown(summary, experiment, trials)
    lines.append("")
    for table in record.tables:
      lines += TABLES[table](sub) + [""]
    scales = {metric: _shared_scale(sub, metric) for metric, _ in metrics}
    for setup_id in sorted(sub["setup_id"].unique()) if record.maps else ():
      lines.append(f"### {setup_id}")
      for metric, label in metrics:
        name = f"{setup_id}-{metric}.png"
        setup_figure(sub[sub["setup_id"] == setup_id], setup_id, metric, label,
                     os.path.join(fig_dir, name), scales[metric])
        drawn.append(name)
        shown = ("median completion time and the best cell's survival curve"
                 if metric == TIME_METRIC else label)
        lines.append(f"- [{shown}](figures/{name})")
      lines.append("")
  for stale in sorted(set(os.listdir(fig_dir)) - set(drawn)):  # an overview split since
    if stale.startswith("overview-") and stale.endswith(".png"):
      os.remove(os.path.join(fig_dir, stale))
  path = os.path.join(out_dir, "report.md")
  write_text("\n".join(lines), path)
  return path
