"""The sweep CLI end to end: smoke preset, resume after SIGKILL, config refusal, sharding over
4 CPU devices, bad input, NaN handling in summaries."""

import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
import time
import warnings

import jax
import numpy as np
import pandas as pd
import pytest

from swarmjax.analysis.summary import summarize, wilson_interval
from swarmjax.cli import main
from swarmjax.runs import chunks as chunk_runner
from swarmjax.runs import storage, sweep
from swarmjax.runs.design import SweepConfig
from swarmjax.runs.progress import Progress
from swarmjax.runs.storage import read_metadata
from swarmjax.runs.sweep import run_sweep
from swarmjax.sim.physics import Physics

# MJX rollouts and their compiles: the quick subset (-m "not slow") leaves them out.
pytestmark = pytest.mark.slow

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# One small setup in six chunks of 8 trials, used by the resume and sharding tests.
TINY = ["--experiment", "chain_formation", "--strategy", "moving", "--robots", "3",
        "--grid", "0.1,1.0", "--seeds", "0-11", "--steps", "300", "--chunk", "8", "--no-report"]


def tiny_config():
  return SweepConfig(experiments=("chain_formation",), strategies=("moving",), robots=(3,),
                     grid=(0.1, 1.0), seeds=tuple(range(12)), steps=300)


def cli(*args, env_extra=None, **kwargs):
  env = dict(os.environ, PYTHONPATH=ROOT, **(env_extra or {}))
  return subprocess.Popen([sys.executable, "-m", "swarmjax", "sweep", *args], cwd=ROOT, env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
  """The tiny sweep, uninterrupted, on one device in this process."""
  out = str(tmp_path_factory.mktemp("reference"))
  run_sweep(tiny_config(), out, chunk=8, progress=False, report=False)
  return pd.read_parquet(os.path.join(out, "chain_formation-moving-n3.parquet"))


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
  """A persistent compilation cache shared by the subprocesses."""
  return {"JAX_COMPILATION_CACHE_DIR": str(tmp_path_factory.mktemp("jax-cache"))}


def test_smoke_preset_end_to_end(tmp_path):
  out = str(tmp_path / "smoke")
  assert main(["sweep", "--preset", "smoke", "--out", out, "--quiet"]) == 0
  names = set(os.listdir(out))
  assert {"chain_formation-moving-n5.parquet", "goal_search-moving-d180.parquet", "summary.csv",
          "sweep.json", "report.md", "figures"} <= names
  assert ".chunks" not in names
  table = pd.read_parquet(os.path.join(out, "goal_search-moving-d180.parquet"))
  assert len(table) == 3 * 3 * 4
  required = ["experiment", "strategy", "n_robots", "prey_distance_cm", "p_expl_chain",
              "p_chain_expl", "seed", "n_chains", "max_distance_m", "success",
              "completion_time_s", "max_penetration_m", "nan"]
  assert set(required) <= set(table.columns)
  assert (table["prey_distance_cm"] == 180).all()
  assert not table.duplicated(["p_expl_chain", "p_chain_expl", "seed"]).any()
  meta = read_metadata(os.path.join(out, "goal_search-moving-d180.parquet"))
  assert meta["seeds"] == [0, 1, 2, 3] and meta["config"]["steps"] == 300
  assert "swarmjax_version" in meta and meta["compile_s"] > 0
  assert meta["devices"] == [f"1 x {jax.devices()[0].device_kind}"]
  assert len(meta["commits"]) == 1
  chain = pd.read_parquet(os.path.join(out, "chain_formation-moving-n5.parquet"))
  assert chain["prey_distance_cm"].isna().all()
  with open(os.path.join(out, "summary.csv")) as f:
    assert json.loads(f.readline().removeprefix("# swarmjax "))["seeds"] == [0, 1, 2, 3]
  summary = pd.read_csv(os.path.join(out, "summary.csv"), comment="#")
  assert len(summary) == 2 * 9 and (summary["n_trials"] == 4).all()
  figures = os.listdir(os.path.join(out, "figures"))
  assert "goal_search-moving-d180-success.png" in figures
  assert "chain_formation-moving-n5-n_chains.png" in figures
  with open(os.path.join(out, "report.md")) as f:
    index = f.read()
  assert all(name in index for name in figures)
  assert "goal_search-distance.png" in figures and "| goal_search-moving-d180 |" in index


def test_best_pairs_ranks_by_success_then_completion_time():
  from swarmjax.analysis.report import best_pairs
  rows = [("a", 0.01, 0.1, 0.5, 400.0), ("a", 0.1, 0.1, 0.9, 300.0), ("a", 1.0, 0.1, 0.9, 200.0),
          ("b", 0.01, 0.1, 0.2, 900.0), ("b", 0.1, 0.1, 0.0, 1000.0)]
  summary = pd.DataFrame(rows, columns=["setup_id", "p_expl_chain", "p_chain_expl",
                                        "success_rate", "completion_time_s_mean"])
  best = best_pairs(summary.assign(experiment="goal_search"), "goal_search")
  assert best["setup_id"].tolist() == ["a", "b"]
  assert best["p_expl_chain"].tolist() == [1.0, 0.01]


def start_and_wait_for_a_chunk(out, cache):
  """(process, chunk folder) of the tiny sweep started into ``out``, once its first chunk is
  written (or it ended)."""
  first = cli(*TINY, "--out", out, env_extra=cache)
  chunks = os.path.join(out, ".chunks", "chain_formation-moving-n3")
  deadline = time.time() + 300
  while time.time() < deadline and first.poll() is None:
    if os.path.isdir(chunks) and any(n.endswith(".parquet") for n in os.listdir(chunks)):
      break
    time.sleep(0.02)
  return first, chunks


def test_a_second_ctrl_c_stops_at_once_and_the_rerun_completes(tmp_path, reference, cache):
  out = str(tmp_path / "twice")
  first, chunks = start_and_wait_for_a_chunk(out, cache)
  first.send_signal(signal.SIGINT)
  time.sleep(0.05)
  first.send_signal(signal.SIGINT)
  _, err = first.communicate(timeout=300)
  assert first.returncode in (3, 130), err  # 3 only where the sweep ended between the two
  assert "Traceback" not in err
  if first.returncode == 130:
    assert "stopped at once" in err
  second = cli(*TINY, "--out", out, env_extra=cache)
  _, err = second.communicate(timeout=600)
  assert second.returncode == 0, err
  pd.testing.assert_frame_equal(
      pd.read_parquet(os.path.join(out, "chain_formation-moving-n3.parquet")), reference)


def test_sigkill_then_resume_gives_the_uninterrupted_tables(tmp_path, reference, cache):
  out = str(tmp_path / "killed")
  first, chunks = start_and_wait_for_a_chunk(out, cache)
  first.send_signal(signal.SIGKILL)
  first.wait()
  assert first.returncode == -signal.SIGKILL
  assert not os.path.exists(os.path.join(out, "chain_formation-moving-n3.parquet"))
  done = [n for n in os.listdir(chunks) if n.endswith(".parquet")]
  assert 1 <= len(done) < 6
  second = cli(*TINY, "--out", out, env_extra=cache)
  _, err = second.communicate(timeout=600)
  assert second.returncode == 0, err
  first_line = next(line for line in err.splitlines() if line.startswith("["))
  assert int(first_line.split()[1].split("/")[0]) >= 8 * (len(done) + 1)  # skipped what was done
  resumed = pd.read_parquet(os.path.join(out, "chain_formation-moving-n3.parquet"))
  pd.testing.assert_frame_equal(resumed, reference)


def test_time_limit_stops_between_chunks_and_the_rerun_completes(tmp_path, reference):
  out = str(tmp_path / "limited")
  # time-limited, not complete: exit status 4
  assert main(["sweep", *TINY, "--out", out, "--time-limit", "0", "--quiet"]) == 4
  assert not os.path.exists(os.path.join(out, "chain_formation-moving-n3.parquet"))
  chunk_dir = os.path.join(out, ".chunks", "chain_formation-moving-n3")
  assert [p for p in os.listdir(chunk_dir) if p.endswith(".parquet")] == []
  run_sweep(tiny_config(), out, chunk=8, progress=False, report=False, time_limit=1e6)
  table = pd.read_parquet(os.path.join(out, "chain_formation-moving-n3.parquet"))
  pd.testing.assert_frame_equal(table, reference)
  os.makedirs(chunk_dir)  # stale chunks beside the finished table, as an older copy leaves them
  open(os.path.join(chunk_dir, "00000.parquet"), "w").close()
  run_sweep(tiny_config(), out, chunk=8, progress=False, report=False, time_limit=1e6)
  assert not os.path.exists(os.path.join(out, ".chunks"))


def test_other_config_into_the_same_folder_is_refused(tmp_path):
  out = str(tmp_path / "one")
  config = SweepConfig(experiments=("chain_formation",), strategies=("static",), robots=(2,),
                       grid=(1.0,), seeds=(0,), steps=5)
  run_sweep(config, out, progress=False, report=False)
  before = {n: os.path.getmtime(os.path.join(out, n)) for n in os.listdir(out)}
  assert main(["sweep", "--experiment", "chain_formation", "--strategy", "static", "--robots",
               "2", "--grid", "1.0", "--seeds", "1", "--steps", "5", "--out", out]) == 2
  assert before == {n: os.path.getmtime(os.path.join(out, n)) for n in os.listdir(out)}
  # Rerunning the same config finds everything done; --overwrite replaces it, and only it.
  assert main(["sweep", "--experiment", "chain_formation", "--strategy", "static", "--robots",
               "2", "--grid", "1.0", "--seeds", "0", "--steps", "5", "--out", out, "--quiet",
               "--no-report"]) == 0
  foreign = [os.path.join(out, name) for name in ("mine.parquet", "notes.csv", "plan.md")]
  for path in foreign:
    with open(path, "w") as f:
      f.write("a user's file")
  assert main(["sweep", "--experiment", "chain_formation", "--strategy", "static", "--robots",
               "2", "--grid", "1.0", "--seeds", "1", "--steps", "5", "--out", out, "--quiet",
               "--no-report", "--overwrite"]) == 0
  # (another seed, not another horizon: the replacing run reuses the compiled program)
  assert read_metadata(os.path.join(out, "chain_formation-static-n2.parquet"))["seeds"] == [1]
  assert all(open(path).read() == "a user's file" for path in foreign)


def test_four_cpu_devices_give_the_one_device_tables(tmp_path, reference, cache):
  out = str(tmp_path / "sharded")
  flags = os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4"
  run = cli(*TINY, "--out", out, env_extra={**cache, "XLA_FLAGS": flags})
  _, err = run.communicate(timeout=600)
  assert run.returncode == 0, err
  assert "on 4 cpu device(s)" in err
  sharded = pd.read_parquet(os.path.join(out, "chain_formation-moving-n3.parquet"))
  pd.testing.assert_frame_equal(sharded, reference)


def free_port():
  with socket.socket() as s:
    s.bind(("localhost", 0))
    return s.getsockname()[1]


def test_two_processes_share_the_sweep_and_give_the_one_process_tables(tmp_path, reference,
                                                                       cache):
  out = str(tmp_path / "two")
  address = f"localhost:{free_port()}"
  runs = [cli(*TINY, "--out", out, "--coordinator", address, "--num-processes", "2",
              "--process-id", str(i), env_extra=cache) for i in range(2)]
  errors = [run.communicate(timeout=600)[1] for run in runs]
  for run, err in zip(runs, errors):
    assert run.returncode == 0, err
  for i, err in enumerate(errors):
    assert f"process {i} of 2" in err
    assert "24/24 trials" in err  # three of the six chunks each
  table = pd.read_parquet(os.path.join(out, "chain_formation-moving-n3.parquet"))
  pd.testing.assert_frame_equal(table, reference)
  assert os.path.exists(os.path.join(out, "summary.csv"))
  assert not os.path.exists(os.path.join(out, ".chunks"))


BAD = [
    (["--grid", "0,0.5"], "(0, 1]"),
    (["--grid", "0.5,1.5"], "(0, 1]"),
    (["--strategy", "wandering"], "unknown strategy"),
    (["--experiment", "flocking"], "unknown experiment"),
    (["--robots", "0"], ">= 1"),
    (["--robots", "80", "--param", "r_init_rule=fixed"], "do not fit"),
    (["--param", "r_init_rule=grows"], "r_init_rule must be one of"),
    (["--steps", "0"], "steps"),
    (["--steps", "-5"], "steps"),
    (["--prey-distance", "0"], "outside the nest"),
    (["--prey-distance", "-12"], "outside the nest"),
    (["--preset", "huge"], "unknown preset"),
    (["--seeds", "0,0"], "repeat"),
    (["--param", "d_chain=-1"], "d_chain"),
    (["--param", "gravity=1"], "NAME=VALUE"),
    (["--physics", "substeps=4", "--physics", "timestep=0.02"], "t_control"),
    (["--chunk", "0"], "chunk"),
    (["--time-limit", "-1"], "time limit"),
    (["--num-processes", "2"], "need --coordinator"),
    (["--coordinator", "localhost:1", "--num-processes", "2", "--process-id", "2"],
     "--process-id"),
]


@pytest.mark.parametrize("args, message", BAD)
def test_bad_input_is_refused_before_any_compute(tmp_path, capsys, args, message):
  out = str(tmp_path / "never")
  assert main(["sweep", *args, "--out", out]) == 2
  assert message in capsys.readouterr().err
  assert not os.path.exists(out)


@pytest.mark.parametrize("seeds", ["a", "5-2", "1.5"])
def test_seeds_must_be_integers(tmp_path, capsys, seeds):
  with pytest.raises(SystemExit) as exit_info:
    main(["sweep", "--seeds", seeds, "--out", str(tmp_path / "never")])
  assert exit_info.value.code == 2 and "seeds must be integers" in capsys.readouterr().err
  assert not os.path.exists(tmp_path / "never")


def test_unwritable_out_dir_is_refused(tmp_path, capsys):
  blocker = tmp_path / "a-file"
  blocker.write_text("")
  assert main(["sweep", "--preset", "smoke", "--out", str(blocker / "sub")]) == 2
  assert "cannot be written" in capsys.readouterr().err


def test_summary_leaves_out_and_counts_nan_trials():
  rows = []
  for seed, (chains, nan) in enumerate([(1, False), (3, False), (99, True)]):
    rows.append(dict(setup_id="s", experiment="chain_formation", strategy="static", n_robots=5,
                     prey_distance_cm=np.nan, p_expl_chain=0.1, p_chain_expl=0.1, seed=seed,
                     n_chains=chains, max_distance_m=0.5, chain_length=1, success=False,
                     completion_time_s=30.0, max_penetration_m=0.0, nan=nan))
  with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    summary = summarize(pd.DataFrame(rows))
  assert any("1 trial(s) produced NaN" in str(w.message) for w in caught)
  row = summary.iloc[0]
  assert row["n_trials"] == 3 and row["n_nan"] == 1 and row["n_used"] == 2
  assert row["n_chains_mean"] == 2.0


def test_wilson_interval():
  low, high = wilson_interval(8, 10)
  assert abs(low - 0.4902) < 1e-3 and abs(high - 0.9433) < 1e-3
  low, high = wilson_interval(0, 100)
  assert low == 0.0 and 0.03 < high < 0.04
  assert wilson_interval(100, 100)[1] == 1.0
  successes = np.arange(101)
  low, high = wilson_interval(successes, 100)
  assert np.all(low <= successes / 100) and np.all(successes / 100 <= high)
  assert np.all(np.isnan(wilson_interval(0, 0)))


def test_a_config_recorded_before_matmul_precision_existed_reads_as_default_precision():
  old = SweepConfig().to_json()
  del old["physics"]["matmul_precision"]
  assert SweepConfig.from_json(old).physics.matmul_precision == "default"
  assert SweepConfig.from_json(SweepConfig().to_json()) == SweepConfig()


def test_a_folder_recorded_before_matmul_precision_existed_resumes_only_at_default_precision(
    tmp_path):
  old = storage.metadata(SweepConfig())
  del old["config"]["physics"]["matmul_precision"]
  (tmp_path / "sweep.json").write_text(json.dumps(old))
  storage.check_out_dir(str(tmp_path), SweepConfig(), overwrite=False)
  highest = SweepConfig(physics=Physics(matmul_precision="highest"))
  with pytest.raises(ValueError, match="another config"):
    storage.check_out_dir(str(tmp_path), highest, overwrite=False)


def test_ctrl_c_keeps_the_running_chunk_stops_with_one_line_and_resumes(tmp_path, reference,
                                                                       cache):
  out = str(tmp_path / "interrupted")
  first, chunks = start_and_wait_for_a_chunk(out, cache)
  at_signal = len([n for n in os.listdir(chunks) if n.endswith(".parquet")])
  first.send_signal(signal.SIGINT)
  _, err = first.communicate(timeout=300)
  assert first.returncode == 3, err  # interrupted, not complete: a scheduler can tell
  assert "Traceback" not in err and "interrupted:" in err and "carry on" in err
  done = [n for n in os.listdir(chunks) if n.endswith(".parquet")]
  assert at_signal <= len(done) < 6  # nothing finished is thrown away; it stopped early
  assert not os.path.exists(os.path.join(out, sweep.LOCK))
  second = cli(*TINY, "--out", out, env_extra=cache)
  _, err = second.communicate(timeout=600)
  assert second.returncode == 0, err
  resumed = pd.read_parquet(os.path.join(out, "chain_formation-moving-n3.parquet"))
  pd.testing.assert_frame_equal(resumed, reference)


def test_a_second_sweep_on_a_locked_folder_is_refused_and_a_stale_lock_is_taken_over(tmp_path):
  config = SweepConfig(experiments=("chain_formation",), strategies=("static",), robots=(2,),
                       grid=(1.0,), seeds=(0,), steps=5)
  out = tmp_path / "locked"
  out.mkdir()
  lock = out / sweep.LOCK
  lock.write_text(json.dumps({"pid": os.getpid(), "host": socket.gethostname()}))
  with pytest.raises(ValueError, match="being written by another sweep"):
    run_sweep(config, str(out), progress=False, report=False)
  gone = subprocess.Popen([sys.executable, "-c", "pass"])
  gone.wait()
  lock.write_text(json.dumps({"pid": gone.pid, "host": socket.gethostname()}))
  run_sweep(config, str(out), progress=False, report=False)
  assert (out / "chain_formation-static-n2.parquet").exists() and not lock.exists()


def test_the_strategies_of_one_scene_run_as_one_batch_and_give_the_same_tables(tmp_path,
                                                                               capsys):
  # The default batch (16 trials here) holds both setups' chunks (one program, one call); a
  # batch of 8 runs one setup a batch, the second on the program compiled for the first. Same
  # trials either way: on this CPU batches of 8 and 16 compile to the same arithmetic.
  config = SweepConfig(experiments=("chain_formation",), strategies=("static", "aligning"),
                       robots=(2,), grid=(0.1, 1.0), seeds=(0, 1), steps=7)  # a program of its own
  names = ("chain_formation-static-n2", "chain_formation-aligning-n2")
  run_sweep(config, str(tmp_path / "together"), report=False)
  together = capsys.readouterr().err
  assert f"compiled {names[0]} + {names[1]} in" in together and "(batches of 16 trials)" in together
  run_sweep(config, str(tmp_path / "apart"), batch=8, report=False)
  apart = capsys.readouterr().err
  assert f"{names[1]} run(s) the program compiled for its scene already" in apart
  for name in names:
    one = pd.read_parquet(str(tmp_path / "together" / f"{name}.parquet"))
    pd.testing.assert_frame_equal(one, pd.read_parquet(str(tmp_path / "apart" / f"{name}.parquet")))
  meta = {s: read_metadata(str(tmp_path / "together" / f"{s}.parquet")) for s in names}
  assert meta[names[0]]["compile_s"] == meta[names[1]]["compile_s"] > 0  # half the compile each
  # Resumed with one setup done, the other runs alone and gives the same table.
  lost = tmp_path / "together" / f"{names[1]}.parquet"
  before = pd.read_parquet(str(lost))
  os.remove(lost)
  run_sweep(config, str(tmp_path / "together"), report=False)
  assert f"{names[1]} run(s) the program compiled" in capsys.readouterr().err
  pd.testing.assert_frame_equal(pd.read_parquet(str(lost)), before)


def test_a_program_with_fewer_trials_than_the_cap_takes_the_smallest_power_of_two_that_holds_them():
  # A small design on a GPU is not padded up to the full grid's 32,768 trials a batch.
  from swarmjax.runs.chunks import fitted_batch
  assert fitted_batch(1_500, 32_768, 1) == 2_048
  assert fitted_batch(30_000, 32_768, 1) == 32_768  # the full design's scenes: the cap
  assert fitted_batch(100_000, 32_768, 1) == 32_768
  assert fitted_batch(2_048, 32_768, 1) == 2_048 and fitted_batch(1, 32_768, 1) == 1
  assert fitted_batch(1_500, 32_768, 2) == 2 * 1_024  # each device's share
  assert fitted_batch(36, 16, 1) == 16 and fitted_batch(5, 16, 1) == 8  # a CPU's cap of 16


def test_a_design_smaller_than_its_chunk_runs_in_the_batch_that_holds_it(tmp_path):
  from swarmjax.runs.storage import read_metadata
  out = str(tmp_path / "tiny")
  assert main(["sweep", "--experiment", "chain_formation", "--strategy", "moving", "--robots", "3",
               "--grid", "0.1", "--seeds", "0-2", "--steps", "5", "--chunk", "8", "--no-report",
               "--quiet", "--out", out]) == 0
  meta = read_metadata(os.path.join(out, "chain_formation-moving-n3.parquet"))
  assert meta["chunk_batches"] == [4]  # three trials: a batch of 4, not the CPU's 16


def test_a_resumed_run_and_a_shard_compile_the_batch_of_the_whole_design(tmp_path):
  # Two setups of one scene, 6 trials each: the design's 12 take a batch of 16, also when one
  # setup is left to run again or a shard holds half the seeds (6 trials, alone a batch of 8).
  from swarmjax.runs.storage import read_metadata
  base = ["sweep", "--experiment", "chain_formation", "--strategy", "static,moving", "--robots",
          "3", "--grid", "0.1", "--seeds", "0-5", "--steps", "5", "--no-report", "--quiet"]
  out, half = str(tmp_path / "whole"), str(tmp_path / "shard")
  assert main([*base, "--out", out]) == 0
  table = os.path.join(out, "chain_formation-moving-n3.parquet")
  os.remove(table)
  assert main([*base, "--out", out]) == 0
  assert read_metadata(table)["chunk_batches"] == [16]
  assert main([*base, "--shard", "0/2", "--out", half]) == 0
  assert read_metadata(os.path.join(half, "chain_formation-static-n3.parquet"))[
      "chunk_batches"] == [16]


def test_batches_hold_whole_chunks_of_a_scene_up_to_the_cap():
  plans = [("a", 10, list("ABCD"), [0, 1, 2, 3]), ("b", 10, list("EFGH"), [1, 3]),
           ("c", 10, list("IJKL"), [0, 1, 2, 3])]
  batches = chunk_runner.batches(plans, cap=25)
  assert [[(s, k) for s, _, _, k in b] for b in batches] == [
      [("a", 0), ("b", 1)], [("c", 0), ("a", 1)], [("b", 3), ("c", 1)], [("a", 2), ("c", 2)],
      [("a", 3), ("c", 3)]]
  assert batches[0][1][2] == "F"  # the path of b's chunk 1
  full = chunk_runner.batches([("a", 8, list("ABCDEF"), list(range(6)))], cap=16)
  assert [len(b) for b in full] == [2, 2, 2]  # one task's chunks fill a batch too
  assert len(chunk_runner.batches(plans, cap=5)) == 10  # a chunk past the cap runs alone
  assert chunk_runner.batches([("a", 10, ["A"], [])], cap=25) == []


def test_the_eta_counts_the_compiles_still_to_come():
  import io
  stream = io.StringIO()
  bar = Progress(200, stream=stream, compiles=3)
  bar.compiled(20.0)
  bar.update("a", 100, 10.0)  # 10 trials/s: 10 s of trials and 2 compiles of 20 s to come
  assert "ETA 0:00:50" in stream.getvalue()


def test_chain_formation_rows_of_the_summary_leave_the_goal_columns_empty():
  summary = pd.read_csv(os.path.join(ROOT, "results", "smoke", "summary.csv"), comment="#")
  chain = summary[summary["experiment"] == "chain_formation"]
  goal = summary[summary["experiment"] == "goal_search"]
  assert len(chain) and len(goal)
  for column in ("success_rate", "success_low95", "success_high95", "completion_time_s_mean"):
    assert chain[column].isna().all() and goal[column].notna().all(), column


def test_an_experiment_is_one_record(tmp_path, reference, monkeypatch):
  """A toy third experiment (the tiny setup under another name) runs, checks and reports with
  no code of its own, and gives the same trials as the same setup under chain_formation."""
  from swarmjax.analysis.check import check_sweep
  from swarmjax.runs import design
  monkeypatch.setitem(design.EXPERIMENTS, "crowd", design.EXPERIMENTS["chain_formation"])
  config = dataclasses.replace(tiny_config(), experiments=("crowd",))
  out = str(tmp_path / "crowd")
  run_sweep(config, out, chunk=8, progress=False, report=True)
  table = pd.read_parquet(os.path.join(out, "crowd-moving-n3.parquet"))
  assert (table["experiment"] == "crowd").all() and (table["setup_id"] == "crowd-moving-n3").all()
  same = [c for c in reference.columns if c not in ("experiment", "setup_id")]
  pd.testing.assert_frame_equal(table[same], reference[same])
  assert check_sweep(out).ok, check_sweep(out).problems
  assert "## crowd" in open(os.path.join(out, "report.md")).read()


def test_tables_are_the_same_to_the_bit_at_two_chunk_sizes_and_replay_gives_the_rows(tmp_path,
                                                                                    capsys):
  # Every batch runs at the device's fixed size, so which trials share a chunk or a batch changes
  # no trial; one trial run again alone in a batch of that size gives its recorded row.
  from swarmjax.runs.replay import differences, replay
  small, large = str(tmp_path / "chunk8"), str(tmp_path / "chunk12")
  base = ["sweep", "--experiment", "chain_formation,goal_search", "--strategy", "moving",
          "--robots", "3", "--prey-distance", "60", "--grid", "0.1,1.0", "--seeds", "0-5",
          "--steps", "150", "--no-report", "--quiet"]
  assert main([*base, "--chunk", "8", "--out", small]) == 0
  assert main([*base, "--chunk", "12", "--out", large]) == 0
  for name in ("chain_formation-moving-n3", "goal_search-moving-d60"):
    a = pd.read_parquet(os.path.join(small, f"{name}.parquet"))
    b = pd.read_parquet(os.path.join(large, f"{name}.parquet"))
    pd.testing.assert_frame_equal(a, b)
  table = pd.read_parquet(os.path.join(small, "goal_search-moving-d60.parquet"))
  picked = table.sample(n=20, random_state=0) if len(table) > 20 else table
  for r in picked.itertuples():
    recorded, again, _, size = replay(small, "goal_search-moving-d60", r.p_expl_chain,
                                      r.p_chain_expl, int(r.seed))
    assert size == 16 and differences(recorded, again) == [], (r.p_expl_chain, r.seed)
  assert main(["replay", small, "--setup", "chain_formation-moving-n3", "--cell", "1.0,0.1",
               "--seed", "3"]) == 0
  assert "the same to the bit" in capsys.readouterr().out


def test_a_truncated_chunk_is_reported_set_aside_and_computed_again(tmp_path, reference, cache,
                                                                    capsys):
  out = str(tmp_path / "cut")
  first, chunks = start_and_wait_for_a_chunk(out, cache)
  first.send_signal(signal.SIGKILL)
  first.wait()
  done = sorted(n for n in os.listdir(chunks) if n.endswith(".parquet"))
  path = os.path.join(chunks, done[0])
  with open(path, "r+b") as f:  # a copy cut short
    f.truncate(os.path.getsize(path) // 2)
  assert main(["check", out, "--partial"]) == 1
  assert f"{path} cannot be read" in capsys.readouterr().out
  second = cli(*TINY, "--out", out, env_extra=cache)
  _, err = second.communicate(timeout=600)
  assert second.returncode == 0, err
  assert "set aside" in err and os.path.exists(path + ".corrupt") is False  # gone with .chunks
  pd.testing.assert_frame_equal(
      pd.read_parquet(os.path.join(out, "chain_formation-moving-n3.parquet")), reference)


def test_shards_merge_into_the_unsharded_tables_and_other_designs_are_refused(tmp_path, capsys):
  base = ["sweep", "--experiment", "chain_formation", "--strategy", "moving,static", "--robots",
          "3", "--grid", "0.1,1.0", "--seeds", "0-4", "--steps", "100", "--no-report", "--quiet"]
  whole = str(tmp_path / "whole")
  assert main([*base, "--out", whole]) == 0
  shards = [str(tmp_path / f"shard{i}") for i in range(3)]
  for i, out in enumerate(shards):
    assert main([*base, "--shard", f"{i}/3", "--out", out]) == 0
  assert main(["check", shards[1]]) == 0  # each shard is a sweep of its own seeds (1 and 4)
  merged = str(tmp_path / "merged")
  assert main(["merge", merged, shards[2], shards[0], shards[1], "--no-report"]) == 0
  for name in ("chain_formation-moving-n3", "chain_formation-static-n3"):
    pd.testing.assert_frame_equal(pd.read_parquet(os.path.join(merged, f"{name}.parquet")),
                                  pd.read_parquet(os.path.join(whole, f"{name}.parquet")))
  assert main(["check", merged]) == 0
  assert storage.stored_config(merged) == storage.stored_config(whole)
  capsys.readouterr()
  assert main(["merge", str(tmp_path / "m2"), shards[0], shards[1]]) == 2
  assert "each of 0..2 is needed once" in capsys.readouterr().err
  other = str(tmp_path / "other")
  assert main([*base, "--steps", "50", "--shard", "2/3", "--out", other]) == 0
  assert main(["merge", str(tmp_path / "m3"), shards[0], shards[1], other]) == 2
  assert "ran another design" in capsys.readouterr().err


def test_twenty_robots_run_through_the_command_line(tmp_path, capsys):
  # 20 robots are nv = 60, where MuJoCo's "auto" layout turns sparse (the scene asks for dense):
  # the default physics runs them, and the folder checks.
  out = str(tmp_path / "n20")
  assert main(["sweep", "--experiment", "chain_formation", "--strategy", "moving", "--robots",
               "20", "--seeds", "0-1", "--steps", "3", "--grid", "0.01", "--out", out,
               "--no-report"]) == 0
  table = pd.read_parquet(os.path.join(out, "chain_formation-moving-n20.parquet"))
  assert len(table) == 2 and not table["placement_failed"].any()
  assert main(["check", out]) == 0


def test_a_batch_shows_its_progress_and_stops_inside_at_the_time_limit(tmp_path, reference,
                                                                     capsys):
  # Segments of 100 steps: each shows its progress, and the limit (passed while compiling) stops
  # the batch after its first segment; the rerun gets the uninterrupted tables (the segment
  # length changes no trial).
  out = str(tmp_path / "inside")
  status = run_sweep(tiny_config(), out, chunk=8, report=False, time_limit=2.0, segment=100)
  assert status == "time_limit"
  err = capsys.readouterr().err
  assert "step 100/300 of a batch of 16 trials" in err and "stopped inside a batch" in err
  chunk_dir = os.path.join(out, ".chunks", "chain_formation-moving-n3")
  assert [p for p in os.listdir(chunk_dir) if p.endswith(".parquet")] == []
  assert run_sweep(tiny_config(), out, chunk=8, progress=False, report=False,
                   segment=100) == "complete"
  pd.testing.assert_frame_equal(
      pd.read_parquet(os.path.join(out, "chain_formation-moving-n3.parquet")), reference)
