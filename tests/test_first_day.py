"""What a researcher meets on the first day: no default writes into a committed results folder,
the advice on a refused folder never points at committed files, and repeated values are refused
the same way for every list of a design."""

import os
import subprocess

import pytest

from swarmjax import cli
from swarmjax.runs.design import SweepConfig
from swarmjax.runs.storage import check_out_dir, metadata, tracked_files, write_json

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def committed(path: str) -> bool:
  """Whether ``path`` or anything under it is tracked by git in this checkout."""
  out = subprocess.run(["git", "ls-files", "--", path], cwd=ROOT, capture_output=True, text=True)
  return bool(out.stdout.strip())


def test_no_default_output_lies_in_a_committed_folder(monkeypatch):
  monkeypatch.chdir(ROOT)
  if not committed("results"):
    pytest.skip("a checkout without the committed results")
  parser = cli.build_parser()
  outs = [parser.parse_args(["sweep"]).out,
          os.path.dirname(parser.parse_args(["snapshot"]).out)]
  for out in outs:
    assert out.startswith(cli.SCRATCH) and not committed(out), out
  # calibrate's default folders, for a run and for --from-sweep
  from swarmjax.calibration import command
  source = open(command.__file__).read()
  assert source.count('os.path.join("results", "tmp", "calibration"') == 2
  assert subprocess.run(["git", "check-ignore", "-q", cli.SCRATCH + "/x"], cwd=ROOT).returncode == 0


def test_a_committed_folder_of_another_config_is_refused_without_pointing_at_overwrite():
  folder = os.path.join(ROOT, "results", "smoke")
  if not tracked_files(folder):
    pytest.skip("a checkout without the committed results")
  with pytest.raises(ValueError, match="committed to git") as refused:
    check_out_dir(folder, SweepConfig(seeds=(0, 1)), overwrite=False)
  assert "--overwrite to replace" not in str(refused.value)


def test_an_uncommitted_folder_of_another_config_may_be_overwritten(tmp_path):
  write_json(metadata(SweepConfig(seeds=(0,))), str(tmp_path / "sweep.json"))
  with pytest.raises(ValueError, match="--overwrite to replace it"):
    check_out_dir(str(tmp_path), SweepConfig(seeds=(0, 1)), overwrite=False)
  check_out_dir(str(tmp_path), SweepConfig(seeds=(0, 1)), overwrite=True)


@pytest.mark.parametrize("option, value, repeated", [
    ("--strategy", "moving,moving", "moving"), ("--robots", "5,10,5", "5"),
    ("--prey-distance", "180,225,180", "180"), ("--experiment", "goal_search,goal_search",
                                                 "goal_search"), ("--seeds", "0-3,2", "2")])
def test_repeated_values_are_refused_before_any_compute(option, value, repeated, capsys):
  assert cli.main(["sweep", option, value, "--out", "/nonexistent/never"]) == 2
  err = capsys.readouterr().err
  assert "must not repeat" in err and f"repeated: {repeated}" in err


def test_the_sweep_help_names_its_exit_statuses(capsys):
  with pytest.raises(SystemExit):
    cli.main(["sweep", "--help"])
  text = " ".join(capsys.readouterr().out.split())
  for status in ("0 complete", "2 input refused", "3 interrupted", "4 stopped at --time-limit",
                 "130 a second Ctrl-C"):
    assert status in text


@pytest.mark.parametrize("argv", [["report", "results/smoke"],
                                  ["snapshot", "--out", "results/figures/trial-moving-n10.png"]])
def test_replacing_committed_files_needs_overwrite(argv, monkeypatch, capsys):
  monkeypatch.chdir(ROOT)
  if not committed("results/smoke") or not committed("results/figures"):
    pytest.skip("a checkout without the committed results")
  files = ("results/smoke/report.md", "results/figures/trial-moving-n10.png")
  before = {p: os.path.getmtime(os.path.join(ROOT, p)) for p in files}
  assert cli.main(argv) == 2
  assert "committed to git: add --overwrite" in capsys.readouterr().err
  assert before == {p: os.path.getmtime(os.path.join(ROOT, p)) for p in before}


def test_a_corrupt_manifest_or_summary_is_refused_naming_the_file(tmp_path, capsys):
  import shutil
  smoke = os.path.join(ROOT, "results", "smoke")
  if not os.path.isdir(smoke):
    pytest.skip("a checkout without the committed results")
  folder = tmp_path / "smoke"
  shutil.copytree(smoke, folder)
  summary = folder / "summary.csv"
  lines = summary.read_text().splitlines(True)
  summary.write_text(lines[0][:40] + "\n" + "".join(lines[1:]))  # metadata line cut short
  assert cli.main(["check", str(folder)]) == 2
  assert f"{summary}: its first line is not the metadata" in capsys.readouterr().err
  manifest = folder / "sweep.json"
  manifest.write_text(manifest.read_text()[:300])
  assert cli.main(["check", str(folder)]) == 2
  assert f"{manifest} is not valid JSON" in capsys.readouterr().err


def test_compare_says_when_the_configs_differ_and_in_what(tmp_path, capsys):
  from swarmjax.runs.storage import stored_config
  smoke = os.path.join(ROOT, "results", "smoke")
  if not os.path.isdir(smoke):
    pytest.skip("a checkout without the committed results")
  import shutil
  other = tmp_path / "other"
  shutil.copytree(smoke, other)
  recorded = metadata(SweepConfig.from_json(stored_config(smoke)))
  recorded["config"]["steps"] = 10_000
  recorded["config"]["params"]["v_max"] = 0.075
  write_json(recorded, str(other / "sweep.json"))
  assert cli.main(["compare", smoke, str(other)]) == 0
  out = capsys.readouterr().out
  assert "ran different configs" in out and "steps: 300 -> 10000" in out
  assert "params.v_max: 0.15 -> 0.075" in out
  assert cli.main(["compare", smoke, smoke]) == 0
  assert "different configs" not in capsys.readouterr().out


def test_a_closed_pipe_ends_compare_without_a_traceback():
  smoke = os.path.join(ROOT, "results", "smoke")
  if not os.path.isdir(smoke):
    pytest.skip("a checkout without the committed results")
  read_end, write_end = os.pipe()
  os.close(read_end)  # the reader is gone before the first line: every write fails
  done = subprocess.run(["python3", "-m", "swarmjax", "compare", smoke, smoke], cwd=ROOT,
                        stdout=write_end, stderr=subprocess.PIPE, text=True, timeout=300,
                        env=dict(os.environ, PYTHONPATH=ROOT))
  os.close(write_end)
  assert "Traceback" not in done.stderr and "BrokenPipe" not in done.stderr, done.stderr
  assert done.returncode == 0


def test_overwrite_removes_the_report_s_figures_and_keeps_foreign_files(tmp_path):
  from swarmjax.runs.storage import clear_sweep
  config = SweepConfig(experiments=("goal_search",), strategies=("moving",),
                       prey_distances_cm=(180,), seeds=(0,))
  write_json(metadata(config), str(tmp_path / "sweep.json"))
  figures = tmp_path / "figures"
  figures.mkdir()
  ours = ["goal_search-moving-d180-success.png", "overview-goal_search-success.png",
          "goal_search-distance.png"]
  theirs = ["my-plot.png", "notes.txt", "goal_search-moving-d180-success.svg"]
  for name in ours + theirs:
    (figures / name).write_text("x")
  (tmp_path / "goal_search-moving-d180.parquet").write_text("x")
  clear_sweep(str(tmp_path))
  assert sorted(os.listdir(figures)) == sorted(theirs)
  assert sorted(os.listdir(tmp_path)) == ["figures"]
