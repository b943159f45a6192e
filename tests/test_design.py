"""The design records: the thesis's two experiments by default, and the experiments beyond it
(group size, robot failures, obstacles), one record each."""

import pytest

from swarmjax.runs.design import EXPERIMENTS, THESIS_EXPERIMENTS, SweepConfig


def test_the_default_design_is_the_thesis_s():
  config = SweepConfig()
  assert config.experiments == THESIS_EXPERIMENTS == ("chain_formation", "goal_search")
  assert len(config.setups()) == 24 and "group_size" in EXPERIMENTS


def test_the_group_size_experiment_runs_both_tasks_at_every_size():
  config = SweepConfig(experiments=("group_size",), strategies=("moving", "static"),
                       group_sizes=(5, 20, 80), prey_distances_cm=(180, 270))
  specs = config.setups()
  ids = [s.setup_id for s in specs]
  assert len(ids) == len(set(ids)) == 2 * 3 * 3
  assert "group_size-moving-n20" in ids and "group_size-static-n80-d270" in ids
  chains = [s for s in specs if not s.has_prey]
  assert {s.n_robots for s in chains} == {5, 20, 80} and len(chains) == 6
  goal = [s for s in specs if s.has_prey]
  assert {s.prey_label_cm for s in goal} == {180, 270}
  assert all(s.setup().has_prey == s.has_prey for s in specs)


def test_the_robot_failures_experiment_runs_both_tasks_at_every_rate():
  config = SweepConfig(experiments=("robot_failures",), strategies=("moving",),
                       failure_rates=(0.0, 1e-5, 5e-4), prey_distances_cm=(180,))
  ids = [s.setup_id for s in config.setups()]
  assert ids == ["robot_failures-moving-n10-f0", "robot_failures-moving-d180-f0",
                 "robot_failures-moving-n10-f1em05", "robot_failures-moving-d180-f1em05",
                 "robot_failures-moving-n10-f0p0005", "robot_failures-moving-d180-f0p0005"]
  assert {s.failure_rate for s in config.setups()} == {0.0, 1e-5, 5e-4}
  assert all(s.n_robots == config.goal_robots for s in config.setups())
  for bad, message in (((0.0, -1e-4), "failure rates must be numbers >= 0"),
                       ((1e-4, 1e-4), "failure rates must not repeat")):
    with pytest.raises(ValueError, match=message):
      SweepConfig(experiments=("robot_failures",), failure_rates=bad)


def test_the_obstacles_experiment_runs_goal_search_at_every_count():
  config = SweepConfig(experiments=("obstacles",), strategies=("moving", "static"),
                       obstacle_counts=(0, 20), prey_distances_cm=(180, 270))
  specs = config.setups()
  ids = [s.setup_id for s in specs]
  assert ids[:2] == ["obstacles-moving-d180-o0", "obstacles-moving-d270-o0"]
  assert len(ids) == len(set(ids)) == 2 * 2 * 2 and "obstacles-static-d270-o20" in ids
  assert all(s.has_prey and s.setup().n_obstacles == s.n_obstacles for s in specs)
  assert {s.n_obstacles for s in specs} == {0, 20}
  for bad, message in (((0, -3), "obstacle counts must be integers >= 0"),
                       ((10, 10), "obstacle counts must not repeat"),
                       ((0, 500), "cover")):
    with pytest.raises(ValueError, match=message):
      SweepConfig(experiments=("obstacles",), obstacle_counts=bad)


@pytest.mark.parametrize("axis, values", [("n_robots", (5, 20, 80)),
                                          ("failure_rate", (0.0, 1e-4, 1e-3)),
                                          ("n_obstacles", (0, 10, 40))])
def test_the_axis_figures_draw_both_tasks_against_their_axis(axis, values):
  import matplotlib
  matplotlib.use("Agg")
  import numpy as np
  import pandas as pd

  from swarmjax.analysis.against import against_figure, held_out_by
  rng = np.random.default_rng(0)
  rows = []
  for s in ("static", "moving"):
    for n in values:
      for d in (np.nan, 180.0, 270.0):
        for a in (0.01, 0.1):
          for seed in range(10):
            rows.append({"strategy": s, axis: n, "prey_distance_cm": d, "p_expl_chain": a,
                         "p_chain_expl": 0.01, "seed": seed, "n_chains": rng.integers(1, 4),
                         "max_distance_m": rng.uniform(1, 3),
                         "success": bool(np.isfinite(d) and seed % 3 and n != values[0])})
  trials = pd.DataFrame(rows)
  fig = against_figure(trials, None, axis)
  axes = [ax for ax in fig.axes if ax.has_data()]
  assert len(axes) == 2 + 2  # chains and distance; one success panel a strategy
  assert all([t.get_text() for t in ax.get_xticklabels()] == [f"{v:g}" for v in values]
             for ax in axes)
  held = held_out_by(trials[trials.prey_distance_cm.notna()], axis)
  assert len(held) == 2 * 2 * 3 and ((held.low <= held.success) & (held.success <= held.high)).all()
  assert held[held[axis] == values[0]].success.eq(0).all()
