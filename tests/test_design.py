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
