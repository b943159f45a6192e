"""The design records: the thesis's two experiments by default, and the group-size experiment
beyond it (chain formation and goal search at every group size, one record)."""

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


def test_the_group_size_figure_draws_both_tasks_against_the_group_size():
  import matplotlib
  matplotlib.use("Agg")
  import numpy as np
  import pandas as pd

  from swarmjax.analysis.group_size import group_size_figure, held_out_by_size
  rng = np.random.default_rng(0)
  rows = []
  for s in ("static", "moving"):
    for n in (5, 20, 80):
      for d in (np.nan, 180.0, 270.0):
        for a in (0.01, 0.1):
          for seed in range(10):
            rows.append({"strategy": s, "n_robots": n, "prey_distance_cm": d, "p_expl_chain": a,
                         "p_chain_expl": 0.01, "seed": seed, "n_chains": rng.integers(1, 4),
                         "max_distance_m": rng.uniform(1, 3),
                         "success": bool(np.isfinite(d) and seed % 3 and n > 5)})
  trials = pd.DataFrame(rows)
  fig = group_size_figure(trials, None)
  axes = [ax for ax in fig.axes if ax.has_data()]
  assert len(axes) == 2 + 2  # chains and distance; one success panel a strategy
  assert all(t.get_rotation() == 0 for ax in axes for t in ax.get_xticklabels())
  held = held_out_by_size(trials[trials.prey_distance_cm.notna()])
  assert len(held) == 2 * 2 * 3 and ((held.low <= held.success) & (held.success <= held.high)).all()
  assert held[held.n_robots == 5].success.eq(0).all()
