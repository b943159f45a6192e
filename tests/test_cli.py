"""The command line's surface: --version and --help answer without starting JAX, and the values
the help texts quote are the package's own."""

import os
import subprocess
import sys

import pytest

from swarmjax import cli
from swarmjax.calibration import VARIANT_SETS

NO_JAX = ("import sys; from swarmjax.cli import main\n"
          "try:\n  main({argv})\nexcept SystemExit:\n  pass\n"
          "assert 'jax' not in sys.modules, 'jax was imported'")


@pytest.mark.parametrize("argv", [["--version"], ["--help"], ["sweep", "--help"],
                                  ["calibrate", "--help"], ["snapshot", "--help"]])
def test_help_and_version_do_not_start_jax(argv):
  run = subprocess.run([sys.executable, "-c", NO_JAX.format(argv=argv)], capture_output=True,
                       text=True, timeout=120)
  assert run.returncode == 0, run.stderr
  assert run.stdout.strip()


def test_version():
  run = subprocess.run([sys.executable, "-m", "swarmjax", "--version"], capture_output=True,
                       text=True, timeout=120)
  assert run.stdout.strip() == "swarmjax 0.1.0"


def test_help_lists_every_calibration_set():
  assert set(cli.CALIBRATION_SETS) == set(VARIANT_SETS)


def test_model_readings_and_their_choices_are_in_the_help():
  text = cli.build_parser()._subparsers._group_actions[0].choices["sweep"].format_help()
  assert "leave_rule=tail_no_explorer (one of only_previous, nothing_else, tail_no_explorer)" \
      in " ".join(text.split())


@pytest.mark.parametrize("command", [["calibrate", "--out", "{bad}"],
                                     ["snapshot", "--out", "{bad}/pic.png"]])
def test_unwritable_destinations_are_refused_before_any_compute(  # sweep: test_sweep.py
    command, tmp_path, capsys):
  blocker = tmp_path / "a-file"
  blocker.write_text("not a folder")
  argv = [a.format(bad=str(blocker / "out")) for a in command]
  assert cli.main(argv) == 2
  assert "cannot be written" in capsys.readouterr().err


def test_a_command_keeps_its_compiled_programs_for_the_next_run(tmp_path):
  env = {k: v for k, v in os.environ.items()
         if k not in ("SWARMJAX_NO_CACHE", "JAX_COMPILATION_CACHE_DIR")}
  env["HOME"] = str(tmp_path)
  argv = ["sweep", "--experiment", "chain_formation", "--strategy", "static", "--robots", "2",
          "--grid", "1.0", "--seeds", "0", "--steps", "5", "--no-report", "--quiet", "--out",
          str(tmp_path / "out")]
  run = subprocess.run([sys.executable, "-m", "swarmjax", *argv], env=env, capture_output=True,
                       text=True, timeout=600)
  assert run.returncode == 0, run.stderr
  cache = tmp_path / ".cache" / "swarmjax" / "jax"
  assert cache.is_dir() and any(cache.iterdir())


def test_messages_name_the_kind_of_value_and_count_in_words(capsys):
  assert cli.main(["sweep", "--param", "camera_bins=lots", "--out", "x"]) == 2
  assert "'lots' is not an integer" in capsys.readouterr().err
  from swarmjax.checks import count
  assert (count(1, "setup"), count(24, "setup")) == ("1 setup", "24 setups")


@pytest.mark.parametrize("argv, message", [
    (["--vary", "v_max=0.15+g_mp_last=fast"], "'fast' is not a number"),
    (["--vary", "v_max=0.15+no_such=1"], "expected NAME=VALUE"),
    (["--physics", "substeps=many"], "'many' is not an integer"),
    (["--vary-only"], "--vary-only needs at least one --vary")])
def test_calibrate_refuses_a_bad_variant_or_physics_setting_before_any_compute(
    argv, message, tmp_path, capsys):
  assert cli.main(["calibrate", *argv, "--out", str(tmp_path / "out")]) == 2
  assert message in capsys.readouterr().err
  assert not (tmp_path / "out").exists()


def test_vary_only_runs_the_varied_variants_without_their_base(tmp_path, monkeypatch):
  from swarmjax import calibration as cal
  ran = []

  def run_calibration(config, out, chunk=None, progress=None, batch=None):
    ran.append(config)
    raise KeyboardInterrupt  # stop before any compute; main reports it and returns 130

  monkeypatch.setattr(cal, "run_calibration", run_calibration)
  argv = ["calibrate", "--vary", "v_max=0.15+g_mp_last=0.175", "--vary",
          "joiner_motion=circling", "--out", str(tmp_path / "out")]
  cli.main([*argv, "--vary-only"])
  cli.main(argv)
  assert [[v.name for v in config.variants] for config in ran] == [
      ["v_max=0.15+g_mp_last=0.175", "joiner_motion=circling"],
      ["defaults", "v_max=0.15+g_mp_last=0.175", "joiner_motion=circling"]]
  assert dict(ran[0].variants[0].params) == {"v_max": 0.15, "g_mp_last": 0.175}


def test_substeps_alone_set_the_timestep_that_fills_a_control_step():
  from swarmjax.sim.params import Params
  from swarmjax.sim.physics import Physics
  physics = cli.physics_overrides(["substeps=3"], Params())
  assert physics.substeps == 3 and abs(physics.timestep * 3 - Params().t_control) < 1e-12
  physics.check(Params())
  assert cli.physics_overrides(["substeps=4", "timestep=0.025"], Params()).timestep == 0.025
  assert cli.physics_overrides([], Params()) == Physics()
