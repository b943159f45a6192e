"""The time to success as a survival curve: completion time is censored (a trial that never
reaches the prey records the horizon), so it is never averaged. S(t), the share of trials not yet
successful at time t, is the Kaplan-Meier estimate (no trial is censored before the horizon), its
95% band the Wilson interval of that share; the median is the earliest time at which S(t) <= 1/2,
its 95% interval the set of times at which the band holds 1/2 (Brookmeyer and Crowley's
construction), "> horizon" where fewer than half succeed."""

from typing import NamedTuple

import numpy as np
import pandas as pd

from swarmjax.analysis.summary import Z95, wilson_interval


class Survival(NamedTuple):
  """A right-continuous step function S(t) with its pointwise 95% band: ``s[i]`` holds on
  [t[i], t[i + 1]); ``t[0]`` is 0 and ``t[-1]`` the horizon."""

  t: np.ndarray
  s: np.ndarray
  low: np.ndarray
  high: np.ndarray
  n: int
  successes: int
  horizon: float


def survival(times, success, horizon: float, z: float = Z95) -> Survival:
  """The Kaplan-Meier estimate of the share of trials not yet successful, S(t) = P(T > t), of
  trials that succeed at ``times`` where ``success`` and are censored at ``horizon`` otherwise
  (their times are ignored). With no censoring before the horizon this is (trials without a
  success at or before t) / n; the band is that share's Wilson interval."""
  times = np.asarray(times, float)
  success = np.asarray(success, bool)
  n = len(times)
  events = np.sort(times[success])
  steps = np.unique(events)
  t = np.concatenate([[0.0], steps[steps > 0]])
  if t[-1] < horizon:
    t = np.concatenate([t, [float(horizon)]])
  done = np.searchsorted(events, t, side="right")  # successes at or before t
  left = n - done
  low, high = wilson_interval(left, n, z) if n else (np.full(t.shape, np.nan),) * 2
  with np.errstate(invalid="ignore", divide="ignore"):
    s = left / n if n else np.full(t.shape, np.nan)
  return Survival(t, s.astype(float), np.asarray(low, float), np.asarray(high, float), n,
                  int(success.sum()), float(horizon))


def survival_at(curve: Survival, t) -> np.ndarray:
  """S at time(s) ``t`` (the step holding at t, the right-continuous convention)."""
  index = np.searchsorted(curve.t, np.asarray(t, float), side="right") - 1
  return curve.s[np.clip(index, 0, None)]


def _first_at_or_below(curve: Survival, values, level: float = 0.5) -> float:
  """The earliest step time at which ``values`` (S or a band edge) is <= ``level``; inf when it
  never is before the horizon."""
  at = np.flatnonzero(values <= level)
  return float(curve.t[at[0]]) if at.size else np.inf


def median_time(curve: Survival) -> float:
  """The earliest time at which S(t) <= 1/2, i.e. at least half of the trials have succeeded;
  inf (not reached: "> horizon") where fewer than half succeed."""
  return _first_at_or_below(curve, curve.s)


def median_interval(curve: Survival) -> tuple:
  """95% interval (low, high) of the median: the times at which the band holds 1/2; either end
  inf where it lies past the horizon."""
  return _first_at_or_below(curve, curve.low), _first_at_or_below(curve, curve.high)


def horizon_of(trials: pd.DataFrame) -> float:
  """The completion time a trial that never succeeds records (the run's length): the time of
  any trial without success, else the latest time of all."""
  failed = trials.loc[~trials["success"].astype(bool), TIME_METRIC]
  return float(failed.max() if len(failed) else trials[TIME_METRIC].max())


def trial_survival(trials: pd.DataFrame, horizon: float) -> Survival:
  """``survival`` of a table's non-NaN trials."""
  good = trials[~trials["nan"].astype(bool)] if "nan" in trials else trials
  return survival(good[TIME_METRIC].to_numpy(float), good["success"].to_numpy(bool), horizon)


def format_time(t: float, horizon: float) -> str:
  return f"> {horizon:,.0f} s" if not np.isfinite(t) else f"{t:,.0f} s"


# The censored measure: drawn as survival, never averaged.
TIME_METRIC = "completion_time_s"
