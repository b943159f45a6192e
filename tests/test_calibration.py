"""The calibration scorer on synthetic grids (every claim holds on an ideal one, and each
perturbation breaks the claim it aims at), and the runner's resume and refusal."""

import dataclasses
import glob
import json
import math
import os
import subprocess

import numpy as np
import pandas as pd
import pytest

from swarmjax import calibration as cal
from swarmjax.sim.model import Model
from swarmjax.sim.params import GRID_PROBABILITIES, Params
from swarmjax.sim.physics import Physics

# MJX rollouts and their compiles: the quick subset (-m "not slow") leaves them out.
pytestmark = pytest.mark.slow

RANGES = {("static", 5): (70, 160), ("aligning", 5): (90, 210), ("moving", 5): (90, 210),
          ("static", 10): (105, 275), ("aligning", 10): (160, 390), ("moving", 10): (160, 420)}


def ideal_cells() -> pd.DataFrame:
  """Cells as the thesis describes them: 1-3 chains, most at high P e->c and low P c->e (static,
  aligning), one moving chain, distances spanning the thesis's ranges and falling with both
  probabilities."""
  rows = []
  level = lambda i: max(0.0, min(1.0, (i - 5) / 3))  # noqa: E731  0 up to rank 5, 1 from rank 8
  for (strategy, n), (lo, hi) in RANGES.items():
    for i, p_ec in enumerate(GRID_PROBABILITIES):
      for j, p_ce in enumerate(GRID_PROBABILITIES):
        chains = 1.0 if strategy == "moving" else 1 + 2 * level(i) * level(9 - j + 2)
        rows.append(dict(variant="ideal", strategy=strategy, n_robots=n, p_expl_chain=p_ec,
                         p_chain_expl=p_ce, chains=chains, chains_sd=0.3, chains_se=0.3 / 10,
                         distance=lo + (hi - lo) * (1 - (i + j) / 18), distance_sd=40.0,
                         distance_se=4.0, n=100))
  cells = pd.DataFrame(rows)
  return cells.assign(distance_any_lit=cells.distance, distance_any_lit_sd=40.0,
                      distance_any_lit_se=4.0)


def held(cells):
  table = cal.score(cells)
  return set(table.claim[table.holds])


ALL = {c.id for c in cal.CLAIMS}


def test_every_claim_holds_on_the_ideal_grid():
  assert held(ideal_cells()) == ALL


def where(cells, strategy=None, n=None):
  mask = np.ones(len(cells), bool)
  if strategy is not None:
    mask &= cells.strategy == strategy
  if n is not None:
    mask &= cells.n_robots == n
  return mask


@pytest.mark.parametrize("claim, edit", [
    ("C1", lambda c: c.assign(chains=np.where(where(c, "static"), 4.5, c.chains))),
    ("C2", lambda c: c.assign(chains=np.where(where(c, "aligning"), c.chains + 1.0, c.chains))),
    ("C5", lambda c: c.assign(chains=np.where(where(c, "moving"), 2.5, c.chains))),
    ("C6", lambda c: c.assign(chains_sd=np.where(where(c, "moving"), 0.9, c.chains_sd))),
    ("C7", lambda c: c.assign(chains=np.where(where(c, None, 10) & (c.strategy != "moving"),
                                              c.chains + 0.8, c.chains))),
    ("D1", lambda c: c.assign(distance=np.where(where(c, "static", 5), c.distance * 0.5,
                                                c.distance))),
    ("D3", lambda c: c.assign(distance=np.where(where(c, "moving", 10), c.distance * 1.5,
                                                c.distance))),
    ("D8", lambda c: c.assign(distance=np.where(where(c, None, 10), c.distance * 0.6,
                                                c.distance))),
])
def test_a_perturbation_breaks_its_claim(claim, edit):
  assert claim not in held(edit(ideal_cells()))


def test_static_reaching_as_far_as_aligning_breaks_d5():
  cells = ideal_cells()
  static = cells[where(cells, "static")].distance.to_numpy()
  aligning = where(cells, "aligning")
  cells.loc[aligning, "distance"] = static
  assert "D5" not in held(cells)


def test_distance_rising_with_p_chain_expl_breaks_d4():
  cells = ideal_cells()
  cells["distance"] = cells["distance"] * (1 + 3 * np.log10(cells.p_chain_expl / 0.001))
  assert "D4" not in held(cells)


def test_every_claim_has_a_standard_error_and_d8s_grows_with_the_cells():
  table = cal.score(ideal_cells()).set_index("claim")
  assert np.isfinite(table.se).all() and (table.se >= 0).all()
  assert table.loc["D4", "se"] > 0 and table.loc["D8", "se"] > 0
  noisier = ideal_cells().assign(distance_se=8.0)
  d8 = cal.score(noisier).set_index("claim").loc["D8", "se"]
  assert d8 == pytest.approx(2 * table.loc["D8", "se"])  # the delta method is linear in the SEs
  exact = cal.score(ideal_cells().assign(distance_se=0.0)).set_index("claim")
  assert exact.loc["D4", "se"] == pytest.approx(0, abs=1e-12) and exact.loc["D8", "se"] == 0


def test_the_measure_picks_the_distance_column():
  cells = ideal_cells().assign(distance_any_lit=lambda c: c.distance * 0.4)
  assert "D1" in held(cells)
  table = cal.score(cells, "any_lit")
  assert not table.set_index("claim").loc["D1", "holds"]


def test_a_claim_whose_cells_the_design_lacks_is_not_testable_and_the_rest_still_score():
  cells = ideal_cells()
  table = cal.score(cells[cells.p_expl_chain > 0.005]).set_index("claim")
  assert table.loc["C6", "detail"].startswith("not testable") and not table.loc["C6", "holds"]
  assert np.isnan(table.loc["C6", "value"])
  assert table.loc["C2", "holds"] and table.loc["D8", "holds"]


def test_vary_changes_one_thing_of_the_base_each():
  base = cal.defaults_variant()
  variants = cal.varied(base, [("leave_rule", "only_previous"), ("camera_colour_noise", 0.01),
                               ("leave_rule", "nothing_else")])
  assert [v.name for v in variants] == ["leave_rule=only_previous", "camera_colour_noise=0.01",
                                        "leave_rule=nothing_else"]
  assert variants[0].params == base.params and variants[0].model.leave_rule == "only_previous"
  assert variants[1].model == base.model
  assert variants[1].apply(Params()).camera_colour_noise == 0.01
  assert variants[2].model.leave_rule == "nothing_else"


def test_vary_can_change_several_things_in_one_variant():
  base = cal.defaults_variant()
  both, alone = cal.varied(base, [(("v_max", 0.15), ("g_mp_last", 0.175)), ("v_max", 0.15)])
  assert both.name == "v_max=0.15+g_mp_last=0.175" and both.model == base.model
  p = both.apply(Params())
  assert (p.v_max, p.g_mp_last) == (0.15, 0.175)
  assert alone.apply(Params()).g_mp_last == Params().g_mp_last


def test_variant_sets_cover_every_reading_one_at_a_time():
  variants = cal.VARIANT_SETS["sensitivity"]()
  assert variants[0].name == "v1"
  assert {v.name for v in variants} >= {"leave_rule=tail_no_explorer", "joiner_give_up=lost",
                                        "member_alone=lost", "v_max=0.15"}
  assert all(v.model == Model.v1() or v.params == variants[0].params for v in variants[1:])


def test_run_resumes_from_its_chunks_and_refuses_another_config(tmp_path):
  variants = (cal.Variant("a", Model.v1()), cal.Variant("b", Model(leave_rule="nothing_else")))
  config = cal.CalibrationConfig(variants=variants, robots=(5,), grid=(0.01, 1.0), seeds=(0, 1),
                                 steps=3)
  out = str(tmp_path / "cal")
  first = cal.run_calibration(config, out, chunk=16, progress=False)
  assert len(first) == 2 * 3 * 4 * 2 and set(first.variant) == {"a", "b"}
  chunks = sorted(glob.glob(os.path.join(out, "chunks", "*", "*.parquet")))
  os.remove(chunks[-1])
  again = cal.run_calibration(config, out, chunk=16, progress=False)
  key = ["variant", "strategy", "p_expl_chain", "p_chain_expl", "seed"]
  pd.testing.assert_frame_equal(first.sort_values(key).reset_index(drop=True),
                                again.sort_values(key).reset_index(drop=True))
  other = cal.CalibrationConfig(variants=variants, robots=(5,), grid=(0.01, 1.0),
                                seeds=(0, 1), steps=4)
  with pytest.raises(ValueError, match="another config"):
    cal.run_calibration(other, out, chunk=16, progress=False)


def test_b2_a_lone_moving_chain_of_three_turns_about_once_in_five_minutes_and_holds():
  turns, _, connected = cal.chain_turns()
  assert 0.6 < turns < 1.4  # the thesis: a whole circle; g_mp_last 0.7 made two at 7.5 cm/s
  assert connected == 3


def test_b1_an_explorer_circles_the_nest_at_its_distance():
  seconds, _, radius = cal.explorer_circle(seeds=range(2))
  assert abs(radius - (0.12 + 0.15)) < 0.06  # d_expl from the nest's rim, a little outside
  # Measured 15.1 s at the default 15 cm/s (the thesis: about 10-15 s), and 30.2 s at Table
  # 3.3's 7.5 cm/s: the thesis's contradiction (config.Params.v_max).
  assert 13 < seconds < 17


def test_goal_table_reports_the_best_cell_the_held_out_best_and_the_grid_mean():
  wins = {(0.02, 0.2): {1, 2, 3}, (0.5, 1.0): {0, 2}}  # the second is lucky on the even seeds
  rows = [("v", "static", 180, a, b, seed, seed in wins.get((a, b), ()))
          for a in (0.005, 0.02, 0.1, 0.5) for b in (0.001, 0.02, 0.2, 1.0) for seed in range(4)]
  trials = pd.DataFrame(rows, columns=["variant", "strategy", "prey_distance_cm",
                                       "p_expl_chain", "p_chain_expl", "seed", "success"])
  row = cal.goal_table(trials).iloc[0]
  assert row.best == 0.75 and row.best_pair == (0.02, 0.2)
  assert math.isclose(row.best_se, math.sqrt(0.75 * 0.25 / 4))
  assert row.grid_mean == 5 / 64
  # chosen on the even seeds (the lucky cell), read on the odd ones: it never succeeds there
  assert row.held_out == 0.0 and row.held_out_n == 2
  assert "best_directions" not in row  # trials without the chains' diagnostics
  reached = trials.assign(directions_reached=np.where(trials.success, 1 / 36, 2 / 36),
                          needed_chain_s=np.where(trials.seed == 0, 1000.0, 40.0))
  row = cal.goal_table(reached, horizon=1000.0).iloc[0]
  # the best cell (0.02, 0.2): three seeds found the prey (1/36 each), seed 0 reached 2/36 and
  # never had the needed chain
  assert math.isclose(row.best_directions, (3 / 36 + 2 / 36) / 4) and row.best_needed == 0.75


def test_a_folder_recorded_before_a_physics_or_model_field_existed_is_claimed_as_it_ran(
    tmp_path):
  # Fields missing from an old manifest read as the code that wrote it behaved: for the fields
  # whose default moved, config.PHYSICS_BEFORE_ITS_FIELD and config.MODEL_BEFORE_ITS_FIELD.
  then = Physics(mass_matrix="recomputed", transmission="mjx", constraint="mjx", camera="xla")
  then_model = Model(joiner_motion="away")
  config = cal.CalibrationConfig(variants=(cal.Variant("defaults", then_model),), seeds=(0, 1),
                                 steps=10, physics=then)
  old = config.to_json()
  del old["physics"]["mass_matrix"], old["physics"]["transmission"]
  del old["variants"][0]["model"]["merge_distance"], old["variants"][0]["model"]["joiner_motion"]
  manifest = str(tmp_path / "calibration.json")
  with open(manifest, "w") as f:
    json.dump({"config": old}, f)
  cal.own_folder(manifest, {"config": config.to_json()})  # what that code ran
  for changed in (cal.CalibrationConfig(variants=config.variants, seeds=(0, 1), steps=10),
                  cal.CalibrationConfig(variants=(cal.defaults_variant(),), seeds=(0, 1),
                                        steps=10, physics=then),
                  cal.CalibrationConfig(variants=(cal.Variant("defaults", dataclasses.replace(
                      then_model, merge_distance="perceived")),), seeds=(0, 1), steps=10,
                      physics=then)):
    with pytest.raises(ValueError, match="another config"):
      cal.own_folder(manifest, {"config": changed.to_json()})


def test_a_sweep_folder_is_scored_at_the_parameters_it_recorded(tmp_path, monkeypatch):
  # The committed smoke sweep (moving, 5 robots, 3 x 3 grid): one variant named after the
  # folder, its B1 and B2 scenes at the Params and Physics of its manifest, not today's defaults.
  from swarmjax import cli
  from swarmjax.runs.design import SweepConfig
  from swarmjax.runs.storage import recorded_metadata
  smoke = os.path.join(os.path.dirname(__file__), "..", "results", "smoke")
  asked = []
  monkeypatch.setattr(cal.outputs, "scenes", lambda params, physics, seeds: asked.append(
      (params, physics, seeds)) or {"B1": (14.0, 0.1, 0.3), "B2": (1.0, 0.05, 3)})

  def run(*argv):
    return cli.calibrate(cli.build_parser().parse_args(["calibrate", *argv]))

  scores = run("--from-sweep", smoke, "--out", str(tmp_path), "--b1-seeds", "3")
  config = SweepConfig.from_json(recorded_metadata(smoke)["config"])
  assert asked == [(config.params, config.physics, 3)]
  assert set(scores.variant) == {"smoke"} and len(scores) == 15
  cells = pd.read_csv(tmp_path / "cells.csv")
  assert len(cells) == 9 and (cells.n == 4).all() and set(cells.strategy) == {"moving"}
  assert "| smoke | **" in (tmp_path / "score.md").read_text()
  with pytest.raises(ValueError, match="drop --vary"):
    run("--from-sweep", smoke, "--vary", "v_max=0.1", "--out", str(tmp_path))


def test_a_goal_folder_is_claimed_by_its_record_and_its_table_reads_the_horizon_there(tmp_path):
  config = cal.CalibrationConfig(variants=(cal.defaults_variant(),), seeds=(0, 1), steps=10_000)
  recorded = config.to_json()
  record = {**{k: recorded[k] for k in ("variants", "grid", "steps", "params", "physics")},
            "goal_seeds": [0, 1]}
  manifest = str(tmp_path / "goal.json")
  cal.own_folder(manifest, record)
  cal.own_folder(manifest, record)  # the same run again: accepted
  with pytest.raises(ValueError, match="another config"):
    cal.own_folder(manifest, {**record, "goal_seeds": [0, 1, 2]})
  trials = pd.DataFrame([("defaults", s, d, a, b, seed, False, "1 x test card")
                         for s, d in cal.GOAL_SETUPS for a in (0.01, 0.1)
                         for b in (0.001, 0.1) for seed in (0, 1)],
                        columns=["variant", "strategy", "prey_distance_cm", "p_expl_chain",
                                 "p_chain_expl", "seed", "success", "device"])
  text = cal.write_goal_outputs(str(tmp_path), trials, 1000.0)
  assert "1,000 s" in text and "on 1 x test card" in text
  assert text == open(tmp_path / "goal.md").read()
  # no trial succeeds: every best-cell item and G4 fail but static's 34% at 270 cm, which two
  # seeds a cell cannot tell from 0 (2 SE of the 1/(2n) floor: 0.5); the ordering holds
  scores = pd.read_csv(tmp_path / "goal-score.csv")
  assert len(scores) == 16 and list(scores.claim[scores.holds]) == ["G1", "G5", "G5", "G5"]
  assert os.path.exists(tmp_path / "goal-score.png")
  assert os.path.getsize(tmp_path / "goal-distance.png") > 10_000


def test_goal_claims_score_the_thesis_items_from_cells():
  # best cells at the thesis's values hold, one far below fails; G4 reads the lowest cell at
  # P e->c >= 0.01 only; G5 fails where static beats moving by more than 2 SE.
  rate = {("static", 180): 0.95, ("static", 225): 0.60, ("static", 270): 0.90,
          ("aligning", 180): 0.95, ("aligning", 225): 0.78, ("aligning", 270): 0.56,
          ("moving", 180): 1.0, ("moving", 225): 1.0, ("moving", 270): 0.4,
          ("moving", 315): 0.93, ("moving", 360): 0.84, ("moving", 405): 0.74}
  rows = []
  for (s, d), p in rate.items():
    for a in (0.001, 0.01, 1.0):
      n_win = round(100 * (p if a != 0.001 or s != "moving" else 0.1))
      rows += [("v", s, d, a, 0.1, seed, seed < n_win) for seed in range(100)]
  trials = pd.DataFrame(rows, columns=["variant", "strategy", "prey_distance_cm",
                                       "p_expl_chain", "p_chain_expl", "seed", "success"])
  scores = cal.score_goal(cal.goal_cells(trials)).set_index("item")
  assert not scores.loc["static 270 cm", "holds"] and not scores.loc["moving 270 cm", "holds"]
  assert scores.holds.sum() == 16 - 2 - 1  # and G5 at 270 cm: static 0.90 above moving 0.40
  assert not scores.loc["270 cm", "holds"] and scores.loc["180 cm", "holds"]
  g4 = scores.loc["moving 180 cm, every cell P e->c >= 0.01"]
  assert g4.holds and g4.value == 1.0


@pytest.mark.parametrize("jobs, expected", [
    ("defaults:0-19 --physics substeps=3 --out A",
     ["--variants defaults --seeds 0-19 --physics substeps=3 --out A --chunk 60"]),
    ("sensitivity:0-9 compare:0-19",
     ["--variants sensitivity --seeds 0-9 --chunk 60",
      "--variants compare --seeds 0-19 --chunk 60"]),
    ("defaults:0-19 --vary v_max=0.15 --out A; defaults:0-3 --out B",
     ["--variants defaults --seeds 0-19 --vary v_max=0.15 --out A --chunk 60",
      "--variants defaults --seeds 0-3 --out B --chunk 60"])])
def test_the_device_script_runs_each_calibration_job_with_its_own_arguments(jobs, expected,
                                                                           tmp_path):
  bin_dir = tmp_path / "bin"
  bin_dir.mkdir()
  # drops "-m swarmjax calibrate"
  (bin_dir / "python3").write_text('#!/bin/sh\nshift 3\necho "$@"\n')
  (bin_dir / "python3").chmod(0o755)
  live, out = tmp_path / "live", tmp_path / "out"
  out.mkdir()
  script = os.path.join(os.path.dirname(__file__), "..", "benchmarks", "device", "calibrate.sh")
  env = {**os.environ, "PATH": f"{bin_dir}:{os.environ['PATH']}", "SWARMJAX_SKIP_SETUP": "1",
         "SWARMJAX_LIVE": str(live), "OUT": str(out)}
  run = subprocess.run(["bash", script, "30", "abc", jobs, "--chunk 60"], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=60)
  assert "calibration ended (rc 0)" in run.stdout, run.stdout + run.stderr
  assert (live / "job.log").read_text().splitlines() == expected


def test_the_score_figure_prints_values_that_tell_a_claim_that_fails_from_one_that_holds():
  assert (cal.cell_text(1.389366), cal.cell_text(1.441197)) == ("1.39", "1.44")
  assert (cal.cell_text(162.0172), cal.cell_text(-0.0111), cal.cell_text(float("nan"))) == \
      ("162", "-0.0111", "-")


def test_cells_keep_the_deepest_overlap_and_the_score_flags_one_beyond_the_bound():
  trials = pd.DataFrame(dict(
      variant="v", strategy="static", n_robots=[5, 5, 10, 10], p_expl_chain=0.1, p_chain_expl=0.1,
      seed=[0, 1, 0, 1], n_chains=1, max_distance_m=1.0, max_distance_any_m=1.0,
      max_penetration_m=[0.001, 0.002, 0.0045, 0.0061]))
  cells = cal.cell_table(trials)
  np.testing.assert_allclose(cells.sort_values("n_robots")["max_penetration_mm"], [2.0, 6.1])
  assert cal.overlap_text(cells) == "2.00 mm (5 robots), 6.10 mm (10 robots) **beyond the bound**"
  within = cells.assign(max_penetration_mm=[2.0, 4.5])
  assert "beyond" not in cal.overlap_text(within)
  assert cal.overlap_text(cells.drop(columns="max_penetration_mm")) == "not recorded"


def test_a_cell_some_of_whose_trials_predate_a_diagnostic_has_no_mean_of_it():
  # A run resumed from chunks written before the chains' diagnostics: a cell mixing old and new
  # trials must not report the new trials' mean as the cell's.
  trials = pd.DataFrame(dict(
      variant="v", strategy="static", n_robots=5, p_expl_chain=[0.1, 0.1, 1.0, 1.0],
      p_chain_expl=0.1, seed=[0, 1, 0, 1], n_chains=1, max_distance_m=1.0, max_distance_any_m=1.0,
      chains_started=[3.0, np.nan, 2.0, 4.0], n_lit=[5.0, 4.0, np.nan, 2.0]))
  cells = cal.cell_table(trials).set_index("p_expl_chain")
  assert np.isnan(cells.loc[0.1, "chains_started"]) and cells.loc[1.0, "chains_started"] == 3.0
  # an older diagnostic every table holds keeps the mean of the trials that have it
  assert cells.loc[0.1, "n_lit"] == 4.5 and cells.loc[1.0, "n_lit"] == 2.0
