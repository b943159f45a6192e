"""Per-(setup, pair) summaries of trial tables: means and standard deviations over seeds, and a
95% Wilson interval on the success rate. Trials that produced NaN are left out and counted.
Chain-formation rows leave the goal-search columns (success, completion time) empty."""

import math
import warnings

import numpy as np
import pandas as pd

from swarmjax.runs.design import EXPERIMENTS
from swarmjax.runs.schema import PAIR, SETUP, SUMMARY_MEANS, names, with_added

SETUP_COLUMNS = names(SETUP)
PAIR_COLUMNS = names(PAIR)
MEAN_METRICS = list(SUMMARY_MEANS)
Z95 = 1.959963984540054
GOAL_COLUMNS = ("success_rate", "success_low95", "success_high95", "completion_time_s_mean",
                "completion_time_s_sd")


def wilson_interval(successes, trials, z: float = Z95):
  """Wilson score interval (low, high) for a binomial proportion; NaN where trials == 0. The
  bounds are clipped to bracket the proportion, which rounding alone would miss at 0 and 1
  (a low of 3e-18 at 0 of 100)."""
  successes = np.asarray(successes, float)
  trials = np.asarray(trials, float)
  with np.errstate(invalid="ignore", divide="ignore"):
    p = successes / trials
    denom = 1 + z**2 / trials
    centre = (p + z**2 / (2 * trials)) / denom
    half = z * np.sqrt(p * (1 - p) / trials + z**2 / (4 * trials**2)) / denom
  return np.clip(centre - half, 0.0, p), np.clip(centre + half, p, 1.0)


def summarize(trials: pd.DataFrame) -> pd.DataFrame:
  """One row per (setup, pair) of a trial table (columns as written by the sweep; one older
  than a column the schema added reads as ``schema.ADDED`` says)."""
  trials = with_added(trials)
  n_nan = int(trials["nan"].sum())
  if n_nan:
    warnings.warn(f"{n_nan} trial(s) produced NaN and are left out of the summary means",
                  RuntimeWarning, stacklevel=2)
  keys = SETUP_COLUMNS + PAIR_COLUMNS
  grouped = trials.groupby(keys, dropna=False, sort=True)
  rows = []
  for key, group in grouped:
    good = group[~group["nan"].astype(bool)]
    row = dict(zip(keys, key))
    row["n_trials"] = len(group)
    row["n_nan"] = int(group["nan"].sum())
    row["n_used"] = len(good)
    for metric in MEAN_METRICS:
      row[f"{metric}_mean"] = good[metric].mean() if len(good) else math.nan
      row[f"{metric}_sd"] = good[metric].std(ddof=1) if len(good) > 1 else math.nan
    successes = int(good["success"].sum())
    row["success_rate"] = successes / len(good) if len(good) else math.nan
    row["success_low95"], row["success_high95"] = (
        float(v) for v in wilson_interval(successes, len(good)))
    if pd.isna(row["prey_distance_cm"]):  # no prey: nothing to succeed at
      for column in GOAL_COLUMNS:
        row[column] = math.nan
    row["max_penetration_m"] = group["max_penetration_m"].max()
    rows.append(row)
  return pd.DataFrame(rows)


def compare_grids(a: pd.DataFrame, b: pd.DataFrame, sigmas: float = 3.0) -> pd.DataFrame:
  """Two sweeps' trial tables, setup by setup (those in both) and measure by measure (each
  experiment's ``measures``): the grid means of ``a`` and ``b`` (over the pairs both hold), the
  difference b - a with its SE, and the share of pairs whose cell means differ by at most
  ``sigmas`` combined SEs (a pair whose both cells have no spread counts when they agree). NaN
  trials are left out."""
  rows = []
  a, b = a[~a["nan"].astype(bool)], b[~b["nan"].astype(bool)]
  for setup_id in sorted(set(a["setup_id"]) & set(b["setup_id"])):
    ta, tb = a[a["setup_id"] == setup_id], b[b["setup_id"] == setup_id]
    for column, label in EXPERIMENTS[ta["experiment"].iloc[0]].measures:
      ga, gb = (t.groupby(PAIR_COLUMNS)[column].agg(["mean", "var", "count"]) for t in (ta, tb))
      cells = ga.merge(gb, left_index=True, right_index=True, suffixes=("_a", "_b"))
      if cells.empty:
        continue
      se = np.sqrt(cells["var_a"] / cells["count_a"] + cells["var_b"] / cells["count_b"])
      diff = cells["mean_b"] - cells["mean_a"]
      within = (diff.abs() <= sigmas * se) | ((se == 0) & (diff == 0))
      rows.append({"setup_id": setup_id, "measure": column, "label": label,
                   "mean_a": cells["mean_a"].mean(), "mean_b": cells["mean_b"].mean(),
                   "difference": diff.mean(), "se": float(np.sqrt((se**2).sum())) / len(cells),
                   "pairs": len(cells), "within": float(within.mean())})
  return pd.DataFrame(rows)
