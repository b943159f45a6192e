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

import os
import textwrap
from typing import NamedTuple

import numpy as np
import pandas as pd

from swarmjax.analysis.summary import Z95, summarize, wilson_interval
from swarmjax.runs.design import EXPERIMENTS
from swarmjax.runs.storage import read_trials, recorded_metadata, write_csv, write_text
from swarmjax.sim.model import STRATEGIES

RATE_RANGES = ((0.0, 1.0), (0.0, 0.5))  # colour ranges of a rate's mean and sd
CELL_FONT = 8  # pt, a cell's value
CELL_FONT_SMALL = 7  # pt, its interval below it
TICK_FONT = 7
MAX_PANELS = 6  # an overview of more panels is drawn as one figure per strategy
STRATEGY_COLOURS = dict(zip(STRATEGIES, ("tab:blue", "tab:orange", "tab:green")))
TIME_METRIC = "completion_time_s"


# --- survival of the time to success ---------------------------------------------------------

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


# --- cell statistics ---------------------------------------------------------------------------

class Grid(NamedTuple):
  """A measure on the probability grid: rows p_ec (P expl->chain), columns p_ce; ``value`` the
  cell's estimate, ``text`` and ``second`` its label lines (None: no label), ``constant`` the
  value held by every cell or None."""

  p_ec: np.ndarray
  p_ce: np.ndarray
  value: np.ndarray
  text: np.ndarray
  second: np.ndarray
  n_seeds: int


def _cells(trials: pd.DataFrame):
  good = trials[~trials["nan"].astype(bool)]
  p_ec = np.sort(trials["p_expl_chain"].unique())
  p_ce = np.sort(trials["p_chain_expl"].unique())
  n_seeds = int(trials.groupby(["p_expl_chain", "p_chain_expl"]).size().min())
  return good, p_ec, p_ce, n_seeds


def grid_stats(trials: pd.DataFrame, metric: str):
  """(p_ec values, p_ce values, mean (n_ec, n_ce), sd) over seeds, NaN trials left out."""
  good, p_ec, p_ce, _ = _cells(trials)
  values = good.assign(value=good[metric].astype(float))
  stats = values.groupby(["p_expl_chain", "p_chain_expl"])["value"].agg(["mean", "std"])
  index = pd.MultiIndex.from_product([p_ec, p_ce])
  stats = stats.reindex(index)
  shape = (len(p_ec), len(p_ce))
  return p_ec, p_ce, stats["mean"].to_numpy().reshape(shape), stats["std"].to_numpy().reshape(shape)


def _number(v: float) -> str:
  """Two significant figures, at most 4 characters where it can ("0.45", "3.4", "12", "120")."""
  if not np.isfinite(v):
    return ""
  if v == 0:
    return "0"
  return f"{v:.2g}" if abs(v) < 100 else f"{v:.0f}"


def mean_grid(trials: pd.DataFrame, metric: str) -> Grid:
  """Cell means with the half-width of their 95% interval: Wilson's for the success rate (half
  its width), 1.96 standard errors otherwise."""
  good, p_ec, p_ce, n_seeds = _cells(trials)
  shape = (len(p_ec), len(p_ce))
  mean, half = np.full(shape, np.nan), np.full(shape, np.nan)
  for (a, b), cell in good.groupby(["p_expl_chain", "p_chain_expl"]):
    i, j = np.searchsorted(p_ec, a), np.searchsorted(p_ce, b)
    v = cell[metric].astype(float).to_numpy()
    mean[i, j] = v.mean()
    if metric == "success":
      low, high = wilson_interval(v.sum(), len(v))
      half[i, j] = (high - low) / 2
    elif len(v) > 1:
      half[i, j] = Z95 * v.std(ddof=1) / np.sqrt(len(v))
  form = (lambda v: f"{v:.2f}" if np.isfinite(v) else "") if metric == "success" else _number
  text = np.vectorize(form, otypes=[object])(mean)
  second = np.vectorize(lambda h: f"±{form(h)}" if np.isfinite(h) else "", otypes=[object])(half)
  return Grid(p_ec, p_ce, mean, text, second, n_seeds)


def sd_grid(trials: pd.DataFrame, metric: str) -> Grid:
  p_ec, p_ce, _, sd = grid_stats(trials, metric)
  text = np.vectorize(_number, otypes=[object])(sd)
  return Grid(p_ec, p_ce, sd, text, np.full(sd.shape, "", object), _cells(trials)[3])


def median_grid(trials: pd.DataFrame, horizon: float) -> Grid:
  """Cell medians of the completion time (NaN and unlabelled, drawn grey, where not reached:
  fewer than half succeed) with their 95% interval ("lo-hi", or ">=lo" where its upper end lies
  past the horizon)."""
  good, p_ec, p_ce, n_seeds = _cells(trials)
  shape = (len(p_ec), len(p_ce))
  median = np.full(shape, np.nan)
  text, second = np.full(shape, "", object), np.full(shape, "", object)
  for (a, b), cell in good.groupby(["p_expl_chain", "p_chain_expl"]):
    i, j = np.searchsorted(p_ec, a), np.searchsorted(p_ce, b)
    curve = trial_survival(cell, horizon)
    m, (lo, hi) = median_time(curve), median_interval(curve)
    if np.isfinite(m):
      median[i, j] = m
      text[i, j] = f"{m:.0f}"
      second[i, j] = f"{lo:.0f}-{hi:.0f}" if np.isfinite(hi) else f"≥{lo:.0f}"
  return Grid(p_ec, p_ce, median, text, second, n_seeds)


def constant_value(values):
  """The value every finite cell holds, NaN where none is finite, None where they differ."""
  finite = np.asarray(values, float)
  finite = finite[np.isfinite(finite)]
  if finite.size == 0:
    return np.nan
  return float(finite[0]) if np.all(finite == finite[0]) else None


# --- drawing -----------------------------------------------------------------------------------

def log_edges(values):
  """Cell edges for log-spaced (not necessarily evenly) grid values."""
  v = np.log10(np.asarray(values, float))
  if len(v) == 1:
    return 10 ** np.array([v[0] - 0.5, v[0] + 0.5])
  mid = (v[1:] + v[:-1]) / 2
  return 10 ** np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def _tick_label(v: float) -> str:
  return f"{v:g}"


def heatmap(ax, grid: Grid, title: str, vmin=None, vmax=None, cmap="viridis", frame_best=False):
  """x: P chain->expl, y: P expl->chain, one evenly sized cell per grid value (the values are
  log-spaced), every value labelled horizontally. Each cell shows ``grid.text`` (CELL_FONT) over
  ``grid.second`` (CELL_FONT_SMALL); cells without a value are grey. ``frame_best``: a red frame
  round the highest cell."""
  from matplotlib.patches import Rectangle
  values = np.ma.masked_invalid(np.asarray(grid.value, float))
  rows, cols = values.shape
  mesh = ax.pcolormesh(np.arange(cols + 1) - 0.5, np.arange(rows + 1) - 0.5, values, cmap=cmap,
                       vmin=vmin, vmax=vmax, shading="flat")
  ax.set_facecolor("0.82")
  ax.set_xticks(np.arange(cols), [_tick_label(v) for v in grid.p_ce], rotation=0)
  ax.set_yticks(np.arange(rows), [_tick_label(v) for v in grid.p_ec], rotation=0)
  ax.set_xlim(-0.5, cols - 0.5)
  ax.set_ylim(-0.5, rows - 0.5)
  ax.set_xlabel("P chain->expl (log-spaced)", fontsize=8)
  ax.set_ylabel("P expl->chain (log-spaced)", fontsize=8)
  ax.set_title(title, fontsize=9)
  ax.tick_params(labelsize=TICK_FONT, length=2, pad=2)
  masked = np.ma.getmaskarray(values)
  for i in range(rows):
    for j in range(cols):
      main, small = grid.text[i, j], grid.second[i, j]
      if not main:
        continue
      if masked[i, j]:
        colour = "0.35"
      else:
        r, g, b, _ = mesh.cmap(mesh.norm(values[i, j]))
        colour = "white" if 0.299 * r + 0.587 * g + 0.114 * b < 0.5 else "black"
      if small:
        ax.annotate(main, (j, i), xytext=(0, 0.5), textcoords="offset points", ha="center",
                    va="bottom", fontsize=CELL_FONT, color=colour)
        ax.annotate(small, (j, i), xytext=(0, 0), textcoords="offset points", ha="center",
                    va="top", fontsize=CELL_FONT_SMALL, color=colour)
      else:
        ax.text(j, i, main, ha="center", va="center", fontsize=CELL_FONT, color=colour)
  if frame_best and values.count():
    i, j = np.unravel_index(np.ma.argmax(values), values.shape)
    ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, ec="red", lw=1.8, zorder=5))
  return mesh


def panel_size(grid_cells: int, wide: bool = False) -> tuple:
  """(width, height) in inches of a heatmap panel of ``grid_cells`` per side, roomy enough for
  two lines of 7-8 pt per cell (``wide``: 7 characters a line) and horizontal tick labels."""
  cell_w, cell_h = (0.48 if wide else 0.40), 0.30
  return 1.0 + max(grid_cells, 3) * cell_w, 0.9 + max(grid_cells, 3) * cell_h


def _wrap(fig, text: str, fontsize: float) -> str:
  width = fig.get_figwidth() * 72 / (0.56 * fontsize)
  return textwrap.fill(text, max(int(width), 20))


def suptitle(fig, text: str, fontsize: float = 10, caption: str = "") -> None:
  """A figure title wrapped to the figure's width, and a caption (8 pt) below the panels."""
  fig.suptitle(_wrap(fig, text, fontsize), fontsize=fontsize)
  if caption:
    fig.supxlabel(_wrap(fig, caption, 8), fontsize=8)


def _figure(n_panels, ncols, size, min_width=5.6):
  import matplotlib.pyplot as plt
  nrows = -(-n_panels // ncols)
  fig, axes = plt.subplots(nrows, ncols, squeeze=False, layout="constrained",
                           figsize=(max(size[0] * ncols + 1.0, min_width),
                                    size[1] * nrows + 1.0))
  for ax in axes.flat[n_panels:]:
    ax.axis("off")
  return fig, list(axes.flat[:n_panels])


def _text_figure(title: str, lines: list):
  """A figure that only says why it holds no panel (every one was constant)."""
  import matplotlib.pyplot as plt
  fig = plt.figure(figsize=(6.0, 1.8), layout="constrained")
  fig.text(0.5, 0.4, "\n".join(_wrap(fig, line, 9) for line in lines), ha="center",
           va="center", fontsize=9)
  suptitle(fig, title, 10)
  return fig


def _split_constant(panels: list, describe) -> tuple:
  """(panels whose cells differ, notes naming the constant ones): ``panels`` are (title, Grid,
  ...) tuples; ``describe(title, value)`` words a constant panel."""
  kept, notes = [], []
  for panel in panels:
    value = constant_value(panel[1].value)
    if value is None:
      kept.append(panel)
    else:
      notes.append(describe(panel[0], value))
  return kept, notes


def _save(fig, path, dpi=100):
  """Saves and closes ``fig`` at ``path``, or returns it where ``path`` is None (tests)."""
  if path is None:
    return fig
  import matplotlib.pyplot as plt
  fig.savefig(path, dpi=dpi)
  plt.close(fig)
  return None


def _interval_note(metric: str) -> str:
  if metric == "success":
    return "cell: success rate, below it ± half the width of its 95% Wilson interval"
  return "cell: mean, below it ± 1.96 standard errors (95% interval)"


MEDIAN_NOTE = ("cell: median completion time (s), below it its 95% interval (≥ lo: the upper end "
               "lies past the horizon); grey: fewer than half the trials succeed, median > {h:,.0f}"
               " s (the horizon)")


def _describe(metric, horizon, named=True):
  """Words for a panel whose cells all hold one value (or none); ``named``: its title first."""
  def describe(title, value):
    if metric == TIME_METRIC and np.isnan(value):
      return ((f"{title}: " if named else "")
              + f"median > {horizon:,.0f} s in every cell (fewer than half succeed)")
    return (f"{title}: " if named else "") + f"constant, {_number(value)} in every cell"
  return describe


def survival_axes(ax, curve: Survival, colour, label, show_median=True):
  """Draws S(t) with its band on ``ax``; marks the median where reached."""
  ax.fill_between(curve.t, curve.low, curve.high, step="post", color=colour, alpha=0.13, lw=0)
  ax.step(curve.t, curve.s, where="post", color=colour, lw=1.4, label=label)
  m = median_time(curve)
  if show_median and np.isfinite(m):
    ax.plot([m], [0.5], "o", color=colour, ms=4)


def _survival_frame(ax, horizon):
  ax.axhline(0.5, color="0.5", lw=0.6, ls=":")
  ax.set_xlim(0, horizon)
  ax.set_ylim(0, 1.02)
  ax.set_xlabel("time (s)", fontsize=8)
  ax.set_ylabel("share of trials not yet successful", fontsize=8)
  ax.tick_params(labelsize=TICK_FONT)
  ax.grid(alpha=0.3)


def setup_figure(trials, setup_id, metric, label, path, scale=(None, None)):
  """Heatmaps of one setup and measure, cells labelled with their 95% interval; ``scale``: the
  (mean, sd) upper ends shared by every setup of the folder, so that one colour means one value
  across its figures. A panel whose cells all hold one value is left out and named in the title.
  The completion time is drawn as the cell medians beside the survival curve of the best cell.
  Returns the figure where ``path`` is None."""
  horizon = horizon_of(trials) if metric == TIME_METRIC else None
  if metric == TIME_METRIC:
    grid = median_grid(trials, horizon)
    panels = [("median completion time (s)", grid, (0.0, horizon), "viridis_r")]
    note = MEDIAN_NOTE.format(h=horizon)
  else:
    grid = mean_grid(trials, metric)
    rng = RATE_RANGES[0] if metric == "success" else (0.0, scale[0] or None)
    panels = [("mean", grid, rng, "viridis")]
    note = _interval_note(metric)
    if metric != "success":  # a 0/1 measure's sd follows from its mean
      panels.append(("standard deviation", sd_grid(trials, metric), (0.0, scale[1] or None),
                     "viridis"))
  kept, left_out = _split_constant(panels, _describe(metric, horizon, named=metric != TIME_METRIC))
  title = f"{setup_id}: {label}, {grid.n_seeds} seeds per cell"
  n_panels = len(kept) + (metric == TIME_METRIC)
  if n_panels == 0:
    return _save(_text_figure(title, left_out), path)
  size = panel_size(len(grid.p_ce), wide=metric == TIME_METRIC)
  if metric == TIME_METRIC:  # room for the survival panel
    size = (max(size[0], 4.6), max(size[1], 3.2))
  fig, axes = _figure(n_panels, n_panels, size)
  for ax, (what, g, (lo, hi), cmap) in zip(axes, kept):
    mesh = heatmap(ax, g, what, lo, hi, cmap=cmap, frame_best=metric == "success")
    fig.colorbar(mesh, ax=ax, shrink=0.85).ax.tick_params(labelsize=TICK_FONT)
  if metric == TIME_METRIC:
    ax = axes[-1]
    pair, curve = best_cell_survival(trials, horizon)
    m = median_time(curve)
    survival_axes(ax, curve, "tab:blue", f"median {format_time(m, horizon)}")
    _survival_frame(ax, horizon)
    ax.set_title(f"best cell ({pair[0]:g}, {pair[1]:g}): share not yet successful", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    note = ((note + ". Right: ") if kept else "") + (
        f"Kaplan-Meier S(t) of the best cell's {curve.n} trials (highest success rate), "
        "band: 95% Wilson interval")
  elif metric == "success":
    note += "; red frame: highest cell"
  suptitle(fig, title + "".join(f"; {n}" for n in left_out), 10, note)
  return _save(fig, path)


def best_cell_survival(trials, horizon):
  """(pair, survival) of a goal-search setup's best cell over all its seeds: highest success rate,
  then the least restricted mean time to success (the mean of the recorded times, censored ones
  at the horizon, is the area under S(t) up to it)."""
  good = trials[~trials["nan"].astype(bool)]
  cells = good.groupby(["p_expl_chain", "p_chain_expl"]).agg(
      rate=("success", "mean"), rmst=(TIME_METRIC, "mean")).reset_index()
  best = cells.sort_values(["rate", "rmst"], ascending=[False, True], kind="stable").iloc[0]
  pair = (float(best["p_expl_chain"]), float(best["p_chain_expl"]))
  cell = good[(good["p_expl_chain"] == pair[0]) & (good["p_chain_expl"] == pair[1])]
  return pair, trial_survival(cell, horizon)


def _merge_notes(titles: list, notes: list) -> list:
  """ "a: n", "b: n" -> "a, b: n": the left-out panels that say the same, named together."""
  merged = {}
  for title, note in zip(titles, notes):
    merged.setdefault(note, []).append(title)
  return [f"{', '.join(names)}: {note}" for note, names in merged.items()]


def overview_figures(trials, experiment, metric, label, fig_dir) -> list:
  """Cell maps of one measure for every setup of an experiment, one panel a setup (mean, or the
  median completion time), on one colour scale: one figure ``overview-{experiment}-{metric}.png``
  where it holds at most MAX_PANELS panels, else one per strategy
  (``overview-{experiment}-{metric}-{strategy}.png``); a panel whose cells all hold one value
  is left out and named in the title. Returns the file names (``fig_dir`` None: the figures)."""
  sub = trials[trials["experiment"] == experiment]
  strategies = [s for s in STRATEGIES if s in set(sub["strategy"])]
  column = EXPERIMENTS[experiment].axis
  columns = sorted(sub[column].unique())
  horizon = horizon_of(sub) if metric == TIME_METRIC else None
  grids = {}
  for s in strategies:
    for c in columns:
      cell = sub[(sub["strategy"] == s) & (sub[column] == c)]
      if len(cell):
        grids[s, c] = (median_grid(cell, horizon) if metric == TIME_METRIC
                       else mean_grid(cell, metric))
  finite = [g.value[np.isfinite(g.value)] for g in grids.values()]
  finite = np.concatenate(finite) if finite else np.array([])
  vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
  if metric == "success":
    vmin, vmax = RATE_RANGES[0]
  if metric == TIME_METRIC:
    vmin, vmax = 0.0, horizon
  split = len(grids) > MAX_PANELS
  groups = [(s, [s]) for s in strategies] if split else [(None, strategies)]
  what = "median completion time (s)" if metric == TIME_METRIC else f"mean {label}"
  note = MEDIAN_NOTE.format(h=horizon) if metric == TIME_METRIC else _interval_note(metric)
  if metric == "success":
    note += "; red frame: highest cell"
  n_seeds = min(g.n_seeds for g in grids.values())
  out = []
  for name_part, group in groups:
    panels = [(f"{s}, {EXPERIMENTS[experiment].axis_title.format(c)}", grids[s, c])
              for s in group for c in columns if (s, c) in grids]
    kept, left_out = _split_constant(panels, _describe(metric, horizon, named=False))
    left_out = _merge_notes([p[0] for p in panels if p not in kept], left_out)
    title = (f"{experiment.replace('_', ' ')}" + (f", {name_part}" if name_part else "")
             + f": {what}, {n_seeds} seeds per cell")
    if not kept:
      fig = _text_figure(title, left_out)
    else:
      n_cells = max(len(g.p_ce) for _, g in kept)
      ncols = min(3, len(kept)) if split else min(len(columns), len(kept))
      fig, axes = _figure(len(kept), ncols, panel_size(n_cells, wide=metric == TIME_METRIC))
      for ax, (panel_title, g) in zip(axes, kept):
        mesh = heatmap(ax, g, panel_title, vmin, vmax,
                       cmap="viridis_r" if metric == TIME_METRIC else "viridis",
                       frame_best=metric == "success")
      bar = fig.colorbar(mesh, ax=axes, shrink=0.6, label=label)
      bar.ax.tick_params(labelsize=TICK_FONT)
      suptitle(fig, title + "".join(f"; {n}" for n in left_out), 10, note)
    file = f"overview-{experiment}-{metric}" + (f"-{name_part}" if name_part else "") + ".png"
    if fig_dir is None:
      out.append(fig)
    else:
      _save(fig, os.path.join(fig_dir, file))
      out.append(file)
  return out


# --- goal search: the chosen pair --------------------------------------------------------------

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
        cells.append(form.format(r=r))
        continue
      cell = sub[(sub["setup_id"] == r.setup_id) & (sub["p_expl_chain"] == r.p_expl_chain)
                 & (sub["p_chain_expl"] == r.p_chain_expl)]
      cells.append(median_markdown(trial_survival(cell, horizon)))
    lines.append(f"| {r.setup_id} | {r.p_expl_chain:g} | {r.p_chain_expl:g} | "
                 + " | ".join(cells) + " |")
  return lines


def median_markdown(curve: Survival) -> str:
  """"420 s (310-560)", "> 1,000 s" where not reached."""
  m, (lo, hi) = median_time(curve), median_interval(curve)
  if not np.isfinite(m):
    return format_time(m, curve.horizon)
  high = f"{hi:,.0f}" if np.isfinite(hi) else f"> {curve.horizon:,.0f}"
  return f"{m:,.0f} s ({lo:,.0f}-{high})"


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
  pair, held_out = split_half_best(trials)
  k, n = int(held_out["success"].sum()), len(held_out)
  low, high = wilson_interval(k, n)
  return pair, held_out, (k, n, float(low), float(high))


def _distance_ticks(ax, distances):
  ax.set_xticks(distances, [f"{d:g}" for d in distances], rotation=0)
  if len(distances) == 1:
    ax.set_xlim(distances[0] - 30, distances[0] + 30)


def distance_figure(sub: pd.DataFrame, path):
  """Goal search against the prey distance, one line per strategy, at each distance's best pair
  chosen on the even seeds and measured on the odd ones (so the maximum over 100 cells does not
  bias it): success rate with its 95% interval, and the median completion time with its 95%
  interval where at least half succeed (an open triangle at the horizon where fewer do). The
  median panel is left out where no median is reached."""
  horizon = horizon_of(sub)
  distances = sorted(sub["prey_distance_cm"].unique())
  series = {}
  for strategy in STRATEGIES:
    rows = sub[sub["strategy"] == strategy]
    for distance, setup in rows.groupby("prey_distance_cm"):
      _, held_out, (k, n, lo, hi) = held_out_success(setup)
      curve = trial_survival(held_out, horizon)
      series.setdefault(strategy, []).append(
          (distance, k / n, lo, hi, median_time(curve), *median_interval(curve)))
  any_median = any(np.isfinite(row[4]) for rows in series.values() for row in rows)
  import matplotlib.pyplot as plt
  fig, axes = plt.subplots(1, 2 if any_median else 1, figsize=(10 if any_median else 5.6, 4.2),
                           squeeze=False, layout="constrained")
  axes = axes[0]
  offsets = dict(zip(STRATEGIES, (-4, 0, 4))) if len(distances) > 1 else dict.fromkeys(
      STRATEGIES, 0)
  for strategy, rows in series.items():
    colour = STRATEGY_COLOURS[strategy]
    d, rate, lo, hi, median, mlo, mhi = (np.array(v, float) for v in zip(*rows))
    x = d + offsets[strategy]
    axes[0].errorbar(x, rate, yerr=[rate - lo, hi - rate], color=colour, marker="o", capsize=3,
                     label=strategy)
    if not any_median:
      continue
    reached = np.isfinite(median)
    top = np.where(np.isfinite(mhi), mhi, horizon)
    axes[1].errorbar(x[reached], median[reached],
                     yerr=[median[reached] - mlo[reached], top[reached] - median[reached]],
                     color=colour, marker="o", capsize=3, label=strategy)
    axes[1].plot(x[~reached], np.full((~reached).sum(), horizon), ls="", marker="^", mfc="none",
                 color=colour, ms=7)
  axes[0].set_ylim(-0.02, 1.02)
  axes[0].set_ylabel("success rate (95% Wilson interval)", fontsize=9)
  if any_median:
    axes[1].set_ylim(0, horizon * 1.06)
    axes[1].axhline(horizon, color="0.5", lw=0.6, ls=":")
    axes[1].set_ylabel("median completion time (s), 95% interval", fontsize=9)
    axes[1].plot([], [], ls="", marker="^", mfc="none", color="0.3",
                 label=f"fewer than half succeed: > {horizon:,.0f} s")
    axes[1].set_title("median of the held-out trials; dotted: the horizon", fontsize=9)
  for ax in axes:
    ax.set_xlabel("prey distance label (cm)", fontsize=9)
    _distance_ticks(ax, distances)
    ax.tick_params(labelsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
  note = "" if any_median else (f"; the median completion time is > {horizon:,.0f} s (fewer "
                                "than half succeed) everywhere, so it is not drawn")
  suptitle(fig, "goal search, 10 robots: at each distance's best pair, chosen on the even seeds "
           "and measured on the odd ones" + note, fontsize=9)
  return _save(fig, path)


def success_over_time_figure(sub: pd.DataFrame, path):
  """Share of trials that have reached the prey by time t (1 - S(t)) with its 95% band, per
  strategy (colour) and prey distance (panel), at the best pair chosen on the even seeds, over
  the odd seeds."""
  import matplotlib.pyplot as plt
  distances = sorted(sub["prey_distance_cm"].unique())
  horizon = horizon_of(sub)
  ncols = min(len(distances), 3)
  nrows = -(-len(distances) // ncols)
  fig, axes = plt.subplots(nrows, ncols, figsize=(3.7 * ncols + 0.4, 3.1 * nrows + 0.6),
                           squeeze=False, sharey=True, layout="constrained")
  for ax in axes.flat[len(distances):]:
    ax.axis("off")
  for ax, distance in zip(axes.flat, distances):
    for strategy in STRATEGIES:
      setup = sub[(sub["strategy"] == strategy) & (sub["prey_distance_cm"] == distance)]
      if setup.empty:
        continue
      pair, held_out = split_half_best(setup)
      curve = trial_survival(held_out, horizon)
      colour = STRATEGY_COLOURS[strategy]
      ax.fill_between(curve.t, 1 - curve.high, 1 - curve.low, step="post", color=colour,
                      alpha=0.18, lw=0)
      ax.step(curve.t, 1 - curve.s, where="post", color=colour, lw=1.4,
              label=f"{strategy} ({pair[0]:g}, {pair[1]:g})")
    ax.set_title(f"prey {distance:g} cm", fontsize=9)
    ax.set_xlabel("time (s)", fontsize=8)
    ax.set_xlim(0, horizon)
    ax.set_ylim(0, 1)
    ax.tick_params(labelsize=TICK_FONT)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, title="(P e->c, P c->e)", title_fontsize=7, loc="upper left")
  for row in axes:
    row[0].set_ylabel("share of trials that found the prey", fontsize=8)
  n = len(split_half_best(sub[sub["setup_id"] == sub["setup_id"].iloc[0]])[1])
  suptitle(fig, "goal search: share of trials that have found the prey by time t at each "
           f"strategy's best pair (chosen on the even seeds, drawn from the {n} odd ones), with "
           "its 95% Wilson band", fontsize=9)
  return _save(fig, path)


def survival_figure(sub: pd.DataFrame, path):
  """Kaplan-Meier survival S(t), the share of trials not yet successful, with its 95% band: one
  panel per strategy, one curve per prey distance, at each setup's best pair chosen on the even
  seeds and drawn from the odd ones; the legend gives each curve's median (or "> horizon")."""
  import matplotlib.pyplot as plt
  horizon = horizon_of(sub)
  strategies = [s for s in STRATEGIES if s in set(sub["strategy"])]
  distances = sorted(sub["prey_distance_cm"].unique())
  colours = plt.get_cmap("plasma")(np.linspace(0.0, 0.85, max(len(distances), 2)))
  fig, axes = plt.subplots(1, len(strategies), figsize=(4.3 * len(strategies) + 0.4, 4.3),
                           squeeze=False, sharey=True, layout="constrained")
  for ax, strategy in zip(axes[0], strategies):
    for colour, distance in zip(colours, distances):
      setup = sub[(sub["strategy"] == strategy) & (sub["prey_distance_cm"] == distance)]
      if setup.empty:
        continue
      pair, held_out = split_half_best(setup)
      curve = trial_survival(held_out, horizon)
      survival_axes(ax, curve, colour, f"{distance:g} cm: median "
                    f"{format_time(median_time(curve), horizon)}")
    _survival_frame(ax, horizon)
    ax.set_title(strategy, fontsize=9)
    ax.legend(fontsize=7, loc="lower left", title="prey distance", title_fontsize=7)
  for ax in axes[0][1:]:
    ax.set_ylabel("")
  suptitle(fig, "goal search: share of trials not yet successful over time (Kaplan-Meier; "
           f"every trial without success is censored at the {horizon:,.0f} s horizon), at each "
           "setup's best pair chosen on the even seeds and drawn from the odd ones; band: 95% "
           "Wilson interval; dot: the median, where at least half succeed", fontsize=9)
  return _save(fig, path)


# Extra figures an experiment may name (Experiment.figures): (drawing function of its trials,
# file name suffix, caption) each.
FIGURES = {
    "distance": [(distance_figure, "distance", "against the prey distance")],
    "over_time": [(success_over_time_figure, "over-time", "success over time"),
                  (survival_figure, "survival",
                   "share of trials not yet successful over time (Kaplan-Meier)")],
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
    for metric, label in metrics:
      for name in overview_figures(sub, experiment, metric, label, fig_dir):
        drawn.append(name)
        lines.append(f"![{experiment} {metric}](figures/{name})")
    for figure in record.figures:
      for draw, suffix, caption in FIGURES[figure]:
        name = f"{experiment}-{suffix}.png"
        draw(sub, os.path.join(fig_dir, name))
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
    for setup_id in sorted(sub["setup_id"].unique()):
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
