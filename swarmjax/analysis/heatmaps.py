"""Heatmaps on the probability grid: per-cell statistics of a measure over seeds, each cell
carrying its value and the half-width of its 95% interval, and the figure helpers the report's
figures share (sizes, titles that fit, panels left out where constant)."""

import textwrap
from typing import NamedTuple

import numpy as np
import pandas as pd

from swarmjax.analysis.summary import Z95, wilson_interval
from swarmjax.analysis.survival import TIME_METRIC, median_interval, median_time, trial_survival

RATE_RANGES = ((0.0, 1.0), (0.0, 0.5))  # colour ranges of a rate's mean and sd


CELL_FONT = 8  # pt, a cell's value


CELL_FONT_SMALL = 7  # pt, its interval below it


TICK_FONT = 7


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
