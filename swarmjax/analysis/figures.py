"""The report's figures: per setup and measure, an overview per experiment and measure, goal
search against the prey distance, success over time and the survival of the time to success at
each setup's chosen pair."""

import os

import numpy as np
import pandas as pd

from swarmjax.analysis.heatmaps import (
  MEDIAN_NOTE,
  RATE_RANGES,
  TICK_FONT,
  _describe,
  _figure,
  _interval_note,
  _save,
  _split_constant,
  _text_figure,
  grid_stats,
  heatmap,
  mean_grid,
  median_grid,
  panel_size,
  sd_grid,
  suptitle,
)
from swarmjax.analysis.summary import wilson_interval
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
from swarmjax.runs.schema import needed_in_time
from swarmjax.sim.model import STRATEGIES

MAX_PANELS = 6  # an overview of more panels is drawn as one figure per strategy


STRATEGY_COLOURS = dict(zip(STRATEGIES, ("tab:blue", "tab:orange", "tab:green")))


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




def _shared_scale(trials: pd.DataFrame, metric: str) -> tuple:
  """(largest cell mean, largest cell sd) of ``metric`` over every setup of ``trials``."""
  means, sds = zip(*(grid_stats(t, metric)[2:] for _, t in trials.groupby("setup_id")))
  def top(arrays):  # NaN where a cell holds no value (a time where nothing was found)
    values = np.concatenate([np.ravel(a) for a in arrays])
    values = values[np.isfinite(values)]
    return float(values.max()) if values.size else np.nan
  return top(means), top(sds)


# Why a goal-search trial ends as it does, from the chains' diagnostics (docs/model.md): the
# share of each kind at a setup's held-out pair, drawn bottom to top.
OUTCOME_KINDS = (
    ("found", "found the prey", "tab:green"),
    ("elsewhere", "failed: a chain reached the prey's distance, not the prey", "tab:orange"),
    ("bent", "failed: a chain had the members, never the distance", "tab:purple"),
    ("short", "failed: no chain ever had the members", "0.55"),
)


def outcome_kinds(trials: pd.DataFrame) -> pd.Series:
  """Each trial's OUTCOME_KINDS name: found; else a connected member came within camera range of
  a point at the prey's distance (``directions_reached`` > 0: the chains pointed elsewhere, or
  at the prey with it hidden); else a chain had the members the distance needs
  (``needed_chain_s`` before the horizon) but never reached it; else no chain ever had them."""
  kind = np.where(trials["success"], "found",
                  np.where(trials["directions_reached"] > 0, "elsewhere",
                           np.where(needed_in_time(trials["needed_chain_s"],
                                                   horizon_of(trials)), "bent", "short")))
  return pd.Series(kind, trials.index)


def why_figure(sub: pd.DataFrame, path):
  """Goal search: how the trials at each setup's held-out pair (chosen on the even seeds, drawn
  from the odd ones) end (OUTCOME_KINDS, stacked shares), one panel per strategy, a bar per prey
  distance, with the mean share of the 36 directions round the nest that the chains reached
  (``directions_reached``). Draws the trials that carry the chains' diagnostics; returns False
  without drawing where none does (tables older than them)."""
  if "directions_reached" not in sub:
    return False
  sub = sub[sub["directions_reached"].notna()]
  if sub.empty:
    return False
  import matplotlib.pyplot as plt
  strategies = [s for s in STRATEGIES if s in set(sub["strategy"])]
  distances = sorted(sub["prey_distance_cm"].unique())
  fig, axes = plt.subplots(1, len(strategies),
                           figsize=(max(3.3 * len(strategies) + 0.9, 6.5), 4.6),
                           squeeze=False, sharey=True, layout="constrained")
  labelled = set()  # each kind's label once, on the first bar drawn
  for ax, strategy in zip(axes[0], strategies):
    ring = []
    for i, distance in enumerate(distances):
      setup = sub[(sub["strategy"] == strategy) & (sub["prey_distance_cm"] == distance)]
      if setup.empty:
        ring.append(np.nan)
        continue
      _, held_out = split_half_best(setup)
      shares = outcome_kinds(held_out).value_counts(normalize=True)
      bottom = 0.0
      for name, label, colour in OUTCOME_KINDS:
        share = float(shares.get(name, 0.0))
        ax.bar(i, share, bottom=bottom, color=colour, width=0.7,
               label=None if label in labelled else label)
        labelled.add(label)
        bottom += share
      ring.append(float(held_out["directions_reached"].mean()))
    ax.plot(range(len(distances)), ring, color="k", marker="o", ms=4, lw=1,
            label="mean share of the 36 directions reached")
    ax.set_xticks(range(len(distances)), [f"{d:g}" for d in distances])
    pad = 0.5 + 0.5 * (len(distances) < 3)  # a lone bar keeps a bar's width
    ax.set_xlim(-pad, len(distances) - 1 + pad)
    ax.set_xlabel("prey distance label (cm)", fontsize=8)
    ax.set_title(strategy, fontsize=9)
    ax.set_ylim(0, 1)
    ax.tick_params(labelsize=TICK_FONT)
    ax.grid(alpha=0.3, axis="y")
  axes[0][0].set_ylabel("share of the held-out trials", fontsize=8)
  entries = {}  # label -> its first handle, over the panels
  for ax in axes[0]:
    for handle, label in zip(*ax.get_legend_handles_labels()):
      entries.setdefault(label, handle)
  fig.legend(list(entries.values()), list(entries), loc="outside lower center", ncol=2,
             fontsize=7)
  n = len(split_half_best(sub[sub["setup_id"] == sub["setup_id"].iloc[0]])[1])
  suptitle(fig, "goal search: how the trials end at each setup's best pair (chosen on the even "
           f"seeds, drawn from the {n} odd ones); line: the share of 36 directions round the nest "
           "at the prey's distance that a connected chain had within camera range", fontsize=9)
  return _save(fig, path)
