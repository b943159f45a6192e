"""The report's figures, from hand-made tables (no JAX runs): the survival estimate of the time to
success and its median, degenerate panels left out, horizontal tick labels, readable cell text."""

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("matplotlib")
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from swarmjax.analysis import figures, heatmaps, report, survival  # noqa: E402

GRID = (0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
HORIZON = 1000.0


def curve_of(times, success, horizon=HORIZON):
  return survival.survival(np.array(times, float), np.array(success, bool), horizon)


def test_survival_of_four_trials_two_of_which_never_succeed():
  # Trials succeed at 100 s and 200 s; two never do and record the horizon, where they are
  # censored. S(t) = P(T > t) is right-continuous: a success at t counts at t.
  curve = curve_of([100, 200, HORIZON, HORIZON], [True, True, False, False])
  s = survival.survival_at(curve, [0, 99.9, 100, 150, 200, 250, 999, HORIZON])
  assert s.tolist() == [1.0, 1.0, 0.75, 0.75, 0.5, 0.5, 0.5, 0.5]
  assert curve.t[0] == 0 and curve.t[-1] == HORIZON and (curve.n, curve.successes) == (4, 2)
  # The median is the earliest time with S(t) <= 1/2: half of the trials have succeeded.
  assert survival.median_time(curve) == 200.0
  assert report.median_markdown(curve).startswith("200 s (")
  # The 95% band (Wilson's interval of the share not yet successful) holds the estimate.
  assert np.all(curve.low <= curve.s) and np.all(curve.s <= curve.high)
  assert np.all(curve.low < curve.high)
  low, high = survival.median_interval(curve)
  assert low <= 200.0 and high == np.inf  # 2 of 4 cannot rule out a median past the horizon


def test_the_median_is_not_reached_where_fewer_than_half_succeed():
  curve = curve_of([100, HORIZON, HORIZON, HORIZON], [True, False, False, False])
  assert survival.survival_at(curve, HORIZON) == pytest.approx(0.75)
  assert survival.median_time(curve) == np.inf
  assert report.median_markdown(curve) == "> 1,000 s"
  assert survival.format_time(np.inf, HORIZON) == "> 1,000 s"
  none = curve_of([HORIZON] * 3, [False] * 3)
  assert none.s.tolist() == [1.0, 1.0] and survival.median_time(none) == np.inf


def test_a_success_at_the_horizon_counts_and_a_larger_sample_narrows_the_median():
  at_end = curve_of([HORIZON], [True])
  assert survival.survival_at(at_end, HORIZON) == 0.0
  times = np.arange(1, 101) * 5.0  # 100 trials, all succeed by 500 s
  curve = curve_of(times, np.ones(100, bool))
  assert survival.median_time(curve) == 250.0  # the 50th success: S = 50/100
  low, high = survival.median_interval(curve)
  assert (low, high) == (205.0, 300.0)  # the 41st and 60th successes


def goal_table(rate, strategy="moving", distance=180.0, seeds=20, seed_shift=0):
  """A goal-search setup on the 10 x 10 grid: cell (i, j) succeeds in about ``rate(i, j)`` of
  its trials, at times spread over the horizon."""
  rows = []
  rng = np.random.default_rng(seed_shift)
  for i, a in enumerate(GRID):
    for j, b in enumerate(GRID):
      for seed in range(seeds):
        won = rng.random() < rate(i, j)
        rows.append(dict(setup_id=f"goal_search-{strategy}-d{distance:g}",
                         experiment="goal_search", strategy=strategy, n_robots=10,
                         prey_distance_cm=distance, p_expl_chain=a, p_chain_expl=b, seed=seed,
                         success=won, nan=False, n_chains=1, max_distance_m=1.0,
                         completion_time_s=float(rng.uniform(20, 900)) if won else HORIZON))
  return pd.DataFrame(rows)


def chain_table(value, sd_zero=False, seeds=4):
  rows = []
  for i, a in enumerate(GRID[:3]):
    for j, b in enumerate(GRID[:3]):
      for seed in range(seeds):
        noise = 0.0 if sd_zero else 0.1 * seed
        rows.append(dict(setup_id="chain_formation-moving-n5", experiment="chain_formation",
                         strategy="moving", n_robots=5, prey_distance_cm=np.nan,
                         p_expl_chain=a, p_chain_expl=b, seed=seed, success=False, nan=False,
                         n_chains=value(i, j) + noise, max_distance_m=1.0,
                         completion_time_s=HORIZON))
  return pd.DataFrame(rows)


def heatmap_axes(fig):
  return [ax for ax in fig.axes if ax.get_label() != "<colorbar>" and ax.collections
          and ax.get_xlabel().startswith("P chain")]


def test_a_panel_whose_cells_all_hold_one_value_is_left_out_and_named():
  # The sd is 0 in every cell (every seed gives the cell's value): only the mean is drawn.
  fig = figures.setup_figure(chain_table(lambda i, j: i + j, sd_zero=True),
                            "chain_formation-moving-n5", "n_chains", "number of chains", None)
  assert [ax.get_title() for ax in heatmap_axes(fig)] == ["mean"]
  assert "standard deviation: constant, 0 in every cell" in fig.get_suptitle().replace(
      "\n", " ")
  plt.close(fig)
  # Every panel constant: no axes at all, only the words.
  fig = figures.setup_figure(chain_table(lambda i, j: 2, sd_zero=True),
                            "chain_formation-moving-n5", "n_chains", "number of chains", None)
  assert not fig.axes and "constant, 2 in every cell" in " ".join(t.get_text() for t in fig.texts)
  plt.close(fig)
  # Goal search where no cell reaches its median: the median map is left out, the survival
  # curve of the best cell stays; the distance figure leaves its median panel out.
  table = goal_table(lambda i, j: 0.1 if (i, j) == (3, 4) else 0.0)
  fig = figures.setup_figure(table, "goal_search-moving-d180", "completion_time_s",
                            "completion time (s)", None)
  assert not heatmap_axes(fig) and len(fig.axes) == 1
  assert "median > 1,000 s in every cell" in fig.get_suptitle().replace("\n", " ")
  plt.close(fig)
  fig = figures.distance_figure(table, None)
  assert len(fig.axes) == 1 and "not drawn" in fig.get_suptitle().replace("\n", " ")
  plt.close(fig)


def check_readable(fig):
  """Every heatmap: tick labels horizontal and apart, cell text >= 7 pt."""
  fig.canvas.draw()
  renderer = fig.canvas.get_renderer()
  axes = heatmap_axes(fig)
  assert axes
  for ax in axes:
    for labels in (ax.get_xticklabels(), ax.get_yticklabels()):
      assert labels and all(label.get_rotation() == 0 for label in labels)
      boxes = [label.get_window_extent(renderer) for label in labels if label.get_text()]
      assert len(boxes) == len(labels)
      for first, second in zip(boxes, boxes[1:]):
        assert not first.overlaps(second), (first, second)
    texts = [t for t in ax.texts if t.get_text()]
    assert texts and min(t.get_fontsize() for t in texts) >= 7
    # the cell's value and its interval fit within one cell
    width = ax.get_window_extent(renderer).width / len(ax.get_xticks())
    assert max(t.get_window_extent(renderer).width for t in texts) < width


def test_overview_and_setup_heatmaps_read_at_their_printed_size():
  tables = pd.concat([goal_table(lambda i, j, k=k: (i + j) / 18 * (1 - k / 8), distance=d,
                                 seed_shift=k) for k, d in enumerate((180.0, 225.0, 270.0))]
                     + [goal_table(lambda i, j: 0.6, strategy="static", distance=d)
                        for d in (180.0, 225.0, 270.0, 315.0)])
  figs = figures.overview_figures(tables, "goal_search", "success", "success rate", None)
  assert len(figs) == 2  # 7 panels: one figure per strategy
  for fig in figs:
    check_readable(fig)
    plt.close(fig)
  figs = figures.overview_figures(tables, "goal_search", "completion_time_s",
                                 "completion time (s)", None)
  for fig in figs:
    check_readable(fig)
    plt.close(fig)
  one = tables[tables["setup_id"] == "goal_search-moving-d180"]
  for metric in ("success", "completion_time_s"):
    fig = figures.setup_figure(one, "goal_search-moving-d180", metric, metric, None)
    check_readable(fig)
    plt.close(fig)


def test_cell_labels_carry_the_interval():
  table = goal_table(lambda i, j: 0.5 if i == j else 0.0, seeds=100)
  grid = heatmaps.mean_grid(table, "success")
  assert grid.text[0, 1] == "0.00" and grid.second[0, 1] == "±0.02"  # Wilson: 0 to 0.037
  medians = heatmaps.median_grid(table, HORIZON)
  assert np.isnan(medians.value[0, 1]) and medians.text[0, 1] == ""  # grey: > horizon
  reached = np.isfinite(medians.value)
  assert reached.sum() >= 1 and all("-" in t or "≥" in t for t in medians.second[reached])


def test_survival_and_over_time_figures_draw_a_band_per_curve():
  table = pd.concat([goal_table(lambda i, j: 0.7, distance=d, seed_shift=k)
                     for k, d in enumerate((180.0, 225.0))])
  fig = figures.survival_figure(table, None)
  (ax,) = fig.axes
  assert len(ax.collections) == 2 and len(ax.get_legend().get_texts()) == 2
  assert ax.get_ylabel() == "share of trials not yet successful"
  plt.close(fig)
  fig = figures.success_over_time_figure(table, None)
  assert all(len(ax.collections) == 1 for ax in fig.axes if ax.get_visible() and ax.lines)
  plt.close(fig)


def test_trials_end_found_elsewhere_bent_or_short_and_old_tables_draw_no_why_figure():
  table = goal_table(lambda i, j: 0.3, seeds=8)
  rng = np.random.default_rng(1)
  table["directions_reached"] = np.where(table.success, 1 / 36, rng.choice([0.0, 2 / 36],
                                                                           len(table)))
  table["needed_chain_s"] = rng.choice([50.0, HORIZON], len(table))
  kinds = figures.outcome_kinds(table)
  assert (kinds[table.success] == "found").all()
  failed = ~table.success
  assert (kinds[failed & (table.directions_reached > 0)] == "elsewhere").all()
  bare = failed & (table.directions_reached == 0)
  assert (kinds[bare & (table.needed_chain_s < HORIZON)] == "bent").all()
  assert (kinds[bare & (table.needed_chain_s == HORIZON)] == "short").all()
  fig = figures.why_figure(table, None)
  (ax,) = fig.axes
  heights = [p.get_height() for p in ax.patches]  # one bar of four stacked shares
  assert sum(heights) == pytest.approx(1.0)
  _, held_out = figures.split_half_best(table)
  assert heights[0] == pytest.approx(held_out.success.mean())
  plt.close(fig)
  old = table.assign(directions_reached=np.nan)
  assert figures.why_figure(old, None) is False


def test_the_best_pair_table_of_an_experiment_with_both_tasks_shows_no_success_without_a_prey():
  from swarmjax.analysis.report import best_pairs_markdown
  row = dict(experiment="robot_failures", max_distance_m_sd=0.1, n_chains_mean=1.0,
             n_chains_sd=0.2, p_chain_expl=0.01)
  summary = pd.DataFrame([
      {**row, "setup_id": "robot_failures-moving-n10-f0", "p_expl_chain": p,
       "max_distance_m_mean": d, "success_rate": np.nan, "success_low95": np.nan,
       "success_high95": np.nan} for p, d in ((0.1, 2.0), (1.0, 2.5))] + [
      {**row, "setup_id": "robot_failures-moving-d180-f0", "p_expl_chain": 0.1,
       "max_distance_m_mean": 1.5, "success_rate": 0.9, "success_low95": 0.7,
       "success_high95": 0.97}])
  lines = best_pairs_markdown(summary, "robot_failures")
  assert lines[2].startswith(
      "| robot_failures-moving-d180-f0 | 0.1 | 0.01 | 0.90 (0.70-0.97) | 1.50 +- 0.10 |")
  assert lines[3].startswith("| robot_failures-moving-n10-f0 | 1 | 0.01 | - | 2.50 +- 0.10 |")
  assert not any("nan" in line for line in lines)
