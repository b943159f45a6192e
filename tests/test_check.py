"""`swarmjax check`: the committed smoke results pass; each kind of damage to a copy is caught."""

import json
import os
import re
import shutil

import pandas as pd
import pytest
from conftest import committed

from swarmjax import cli
from swarmjax.analysis.check import check_sweep
from swarmjax.analysis.summary import compare_grids, summarize
from swarmjax.runs.design import SweepConfig
from swarmjax.runs.storage import (
  read_csv_metadata,
  read_metadata,
  read_trials,
  stored_config,
  write_csv,
  write_parquet,
)
from swarmjax.sim.model import Model
from swarmjax.sim.params import Params
from swarmjax.sim.physics import Physics

SMOKE = os.path.join(os.path.dirname(__file__), "..", "results", "smoke")
FULL_GRID_V1 = os.path.join(os.path.dirname(__file__), "..", "results", "sweep-v1")
CALIBRATED = os.path.join(os.path.dirname(__file__), "..", "results", "sweep")
AT_PHYSICS_V2 = os.path.join(os.path.dirname(__file__), "..", "results", "sweep-v2")
TABLE = "chain_formation-moving-n5.parquet"


@pytest.fixture
def sweep_copy(tmp_path):
  out = tmp_path / "sweep"
  shutil.copytree(committed(SMOKE), out)
  return str(out)


def rewrite(out, edit, table=TABLE):
  path = os.path.join(out, table)
  meta = read_metadata(path)
  write_parquet(edit(pd.read_parquet(path)), path, meta)


@pytest.mark.data
def test_committed_smoke_results_pass():
  found = check_sweep(committed(SMOKE))
  assert found.ok, found.problems
  assert (found.n_setups, found.n_trials) == (2, 72)
  assert found.devices == {"1 x cpu"} and len(found.commits) == 1 and found.run_s > 0


@pytest.mark.data
@pytest.mark.slow
def test_committed_first_grid_is_the_full_design_of_the_v1_model_complete_and_consistent():
  """results/sweep-v1 is the full design with the first grid's model (Model.v1, Params.v1),
  run on a GPU in slices; its config was recorded before the model's options and
  before the physics' mass_matrix and transmission, so it reads as MJX's own step."""
  committed(FULL_GRID_V1)
  assert stored_config(FULL_GRID_V1) == SweepConfig(
      params=Params.v1(), model=Model.v1(), physics=Physics.v1()).to_json()
  found = check_sweep(FULL_GRID_V1)
  assert found.ok, found.problems
  assert (found.n_setups, found.n_missing) == (24, 0)
  assert found.n_trials == 240_000 and found.n_nan == 0
  assert all("NVIDIA H" in d for d in found.devices), found.devices  # H100 or H200


def test_partial_check_counts_what_has_not_run(sweep_copy):
  os.remove(os.path.join(sweep_copy, "goal_search-moving-d180.parquet"))
  os.remove(os.path.join(sweep_copy, "summary.csv"))
  assert not check_sweep(sweep_copy).ok
  found = check_sweep(sweep_copy, partial=True)
  assert found.ok and (found.n_setups, found.n_missing) == (1, 1)
  rewrite(sweep_copy, lambda f: f.iloc[1:])
  assert not check_sweep(sweep_copy, partial=True).ok


def test_missing_trial(sweep_copy):
  rewrite(sweep_copy, lambda f: f.iloc[1:])
  assert any("1 trial(s) of the config are missing" in p for p in check_sweep(sweep_copy).problems)


def test_duplicated_trial(sweep_copy):
  rewrite(sweep_copy, lambda f: pd.concat([f, f.iloc[[3]]], ignore_index=True))
  assert any("more than once" in p for p in check_sweep(sweep_copy).problems)


def test_trial_outside_the_config(sweep_copy):
  rewrite(sweep_copy, lambda f: f.assign(seed=f["seed"].where(f.index != 0, 99)))
  problems = check_sweep(sweep_copy).problems
  assert any("not in the config" in p for p in problems)
  assert any("missing" in p for p in problems)


def test_value_out_of_range(sweep_copy):
  rewrite(sweep_copy, lambda f: f.assign(n_chains=f["n_chains"].where(f.index != 5, 99)))
  assert any("n_chains outside" in p for p in check_sweep(sweep_copy).problems)


def test_completion_time_at_the_horizon_passes_and_past_it_does_not(sweep_copy):
  """A trial that reaches the prey on its last step completes at the horizon (seen at 1000 s)."""
  config = SweepConfig.from_json(stored_config(sweep_copy))
  horizon = config.steps * config.params.t_control
  table = "goal_search-moving-d180.parquet"
  summary = os.path.join(sweep_copy, "summary.csv")
  for time, ok in ((horizon, True), (horizon + config.params.t_control, False)):
    rewrite(sweep_copy, lambda f: f.assign(
        success=f["success"].where(f.index != 0, True),
        completion_time_s=f["completion_time_s"].where(f.index != 0, time).astype("float32"),
        prey_found=f["prey_found"].where(f.index != 0, 1).astype("int32"),
        prey_wait_s=f["prey_wait_s"].where(f.index != 0, time).astype("float32")),
        table)
    write_csv(summarize(read_trials(sweep_copy)), summary, read_csv_metadata(summary))
    problems = check_sweep(sweep_copy).problems
    assert ok == (not problems), problems
    assert ok or any("completion_time_s outside" in p for p in problems)


def test_prey_measures_that_contradict_the_success_are_caught(sweep_copy):
  table = "goal_search-moving-d180.parquet"
  def one_more_found(f):  # on a trial without success: no wait recorded, not found at all
    row = f.index[~f["success"].astype(bool)][0]
    return f.assign(prey_found=f["prey_found"].where(f.index != row, 1).astype("int32"))

  rewrite(sweep_copy, one_more_found, table)
  problems = check_sweep(sweep_copy).problems
  assert any("a fixed prey found other than once on success" in p for p in problems), problems
  assert any("prey_wait_s is not empty exactly where" in p for p in problems), problems


def test_summary_that_does_not_match(sweep_copy):
  path = os.path.join(sweep_copy, "summary.csv")
  with open(path) as f:
    first = f.readline()
  table = pd.read_csv(path, comment="#")
  table.loc[0, "n_chains_mean"] += 0.5
  with open(path, "w") as f:
    f.write(first)
    table.to_csv(f, index=False)
  assert any("n_chains_mean" in p for p in check_sweep(sweep_copy).problems)


def test_config_mismatch_and_missing_table(sweep_copy, capsys):
  manifest = os.path.join(sweep_copy, "sweep.json")
  with open(manifest) as f:
    meta = json.load(f)
  meta["config"]["steps"] = 301
  with open(manifest, "w") as f:
    json.dump(meta, f)
  os.remove(os.path.join(sweep_copy, "goal_search-moving-d180.parquet"))
  problems = check_sweep(sweep_copy).problems
  assert any("another config" in p for p in problems)
  assert any("goal_search-moving-d180: table missing" in p for p in problems)
  assert cli.main(["check", sweep_copy]) == 1
  assert re.search(r"^\d+ problems: ", capsys.readouterr().out, re.M)


def test_a_table_with_an_unreadable_config_is_reported_not_raised(sweep_copy):
  path = os.path.join(sweep_copy, TABLE)
  meta = read_metadata(path)
  meta["config"] = {"steps": 300}  # no params, no physics: not a config of any version
  write_parquet(pd.read_parquet(path), path, meta)
  assert any("another config" in p for p in check_sweep(sweep_copy).problems)


@pytest.mark.data
@pytest.mark.slow
def test_the_calibrated_models_grid_is_sound():
  """results/sweep: the full design at the default model and physics, every setup, each trial
  once, no NaN, every overlap inside the bound, with its summary and report; the config is what
  ``swarmjax sweep`` runs with no options."""
  found = check_sweep(committed(CALIBRATED))
  assert found.ok, found.problems
  assert (found.n_setups, found.n_trials, found.n_missing, found.n_nan) == (24, 240_000, 0, 0)
  args = cli.build_parser().parse_args(["sweep", "--out", "results/sweep"])
  assert stored_config(CALIBRATED) == cli.sweep_config(args).to_json()


@pytest.mark.data
@pytest.mark.slow
def test_the_grid_at_physics_v2_is_sound():
  """results/sweep-v2: the same design and model at ``Physics.v2`` (the camera, the contact rows,
  the substeps and the margin differ from today's defaults), resumed across device calls."""
  found = check_sweep(committed(AT_PHYSICS_V2))
  assert found.ok, found.problems
  assert (found.n_setups, found.n_trials, found.n_missing, found.n_nan) == (24, 240_000, 0, 0)
  assert stored_config(AT_PHYSICS_V2) == SweepConfig(physics=Physics.v2()).to_json()


@pytest.mark.data
def test_the_readmes_command_for_the_first_grids_config_gives_it():
  args = cli.build_parser().parse_args(
      ["sweep", "--model", "leave_rule=only_previous", "--model", "joiner_motion=away",
       "--param", "v_max=0.075", "--param", "camera_colour_noise=0.01", "--param",
       "g_mp_last=0.7", "--physics", "mass_matrix=recomputed", "--physics", "transmission=mjx",
       "--physics", "solver_iterations=1", "--physics", "contact_margin=0", "--physics",
       "constraint=mjx", "--physics", "camera=xla", "--physics", "substeps=5"])
  assert cli.sweep_config(args).to_json() == stored_config(committed(FULL_GRID_V1))


def test_a_truncated_table_is_a_problem_that_names_the_file(sweep_copy, capsys):
  path = os.path.join(sweep_copy, TABLE)
  with open(path, "rb") as f:
    head = f.read(500)
  with open(path, "wb") as f:
    f.write(head)
  assert cli.main(["check", sweep_copy]) == 1  # a failed check, not a usage error
  out = capsys.readouterr().out
  assert f"{path} cannot be read" in out and "rerun the sweep" in out


def test_report_rebuilds_a_missing_summary(sweep_copy):
  summary = os.path.join(sweep_copy, "summary.csv")
  with open(summary) as f:
    before = f.read()
  os.remove(summary)
  assert cli.main(["report", sweep_copy]) == 0
  with open(summary) as f:
    assert f.read() == before
  assert check_sweep(sweep_copy).ok


def test_the_best_pair_is_chosen_on_the_even_seeds_and_reported_on_the_odd_ones():
  from swarmjax.analysis.figures import split_half_best
  rows = []
  for pair, even, odd in (((0.1, 0.01), 1.0, 0.2), ((0.5, 0.5), 0.5, 0.9)):
    for seed in range(10):
      rows.append(dict(p_expl_chain=pair[0], p_chain_expl=pair[1], seed=seed,
                       success=(seed % 2 == 0 and even == 1.0) or
                       (seed % 2 == 1 and (seed // 2) < 5 * odd) or
                       (seed % 2 == 0 and (seed // 2) < 5 * even)))
  pair, held_out = split_half_best(pd.DataFrame(rows))
  assert pair == (0.1, 0.01)  # best on the even seeds, though not on the odd ones
  assert set(held_out["seed"]) == {1, 3, 5, 7, 9}
  assert held_out["success"].mean() == pytest.approx(0.2)
  # report.md's held-out table: that pair's odd seeds (1 of 5, Wilson's 95% interval), the pair
  # over all seeds (6 of 10), the best cell (the other pair's 8 of 10) and the grid mean.
  from swarmjax.analysis.report import held_out_markdown
  frame = pd.DataFrame(rows).assign(setup_id="goal_search-static-d180", strategy="static",
                                    prey_distance_cm=180.0)
  assert held_out_markdown(frame)[-1] == (
      "| goal_search-static-d180 | 0.1, 0.01 | 0.20 (0.04-0.62) | 0.60 | 0.80 | 0.700 |")


def test_compare_finds_a_grid_equal_to_itself_and_names_the_setup_that_changed(sweep_copy, capsys):
  same = compare_grids(read_trials(SMOKE), read_trials(sweep_copy))
  assert len(same) == 4 and (same.difference == 0).all() and (same.within == 1).all()
  rewrite(sweep_copy, lambda f: f.assign(n_chains=f.n_chains + 3))  # chain formation only
  changed = compare_grids(read_trials(SMOKE), read_trials(sweep_copy)).set_index(
      ["setup_id", "measure"])
  assert changed.loc[("chain_formation-moving-n5", "n_chains"), "difference"] == pytest.approx(3)
  assert changed.loc[("chain_formation-moving-n5", "n_chains"), "within"] == 0
  assert (changed.drop(("chain_formation-moving-n5", "n_chains")).within == 1).all()
  assert cli.main(["compare", SMOKE, sweep_copy]) == 0
  printed = capsys.readouterr().out
  assert "| chain_formation-moving-n5 | number of chains | 1.75 | 4.75 | +3 " in printed
