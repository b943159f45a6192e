"""Each implementation choice is listed once (``sim/physics.py``, ``sim/model.py``) and keys its
dispatch table; a recorded config that predates a field reads as the code that wrote it ran."""

import dataclasses
import glob
import json
import os
import re
import shutil
import sys

from swarmjax import calibration as cal
from swarmjax.runs.records import MODEL_BEFORE_ITS_FIELD, PHYSICS_BEFORE_ITS_FIELD
from swarmjax.sim import mjx_stages, trial
from swarmjax.sim.model import CHOICES, Model
from swarmjax.sim.physics import CAMERAS, CONSTRAINTS, MASS_MATRICES, TRANSMISSIONS, Physics

DATA = os.path.join(os.path.dirname(__file__), "data")
SIM = os.path.join(os.path.dirname(__file__), "..", "swarmjax", "sim")


def test_the_physics_choices_key_their_dispatch_tables():
  assert set(mjx_stages.TRANSMISSION_STAGES) == set(TRANSMISSIONS)
  assert set(mjx_stages.CONSTRAINT_ROW_STAGES) == set(CONSTRAINTS)
  # "recomputed" is MJX's own step, which keeps its own stages
  assert set(mjx_stages.CONSTANT_MASS_STEPS) | {"recomputed"} == set(MASS_MATRICES)
  # "auto" resolves to one of the others on every backend
  assert set(trial.CAMERA_FUNCTIONS) == set(CAMERAS) - {"auto"}
  assert {Physics().resolved_camera(b) for b in ("cpu", "gpu", "tpu")} <= set(CAMERAS) - {"auto"}


def test_every_reading_the_simulation_tests_for_is_a_listed_choice():
  named = set()
  for path in glob.glob(os.path.join(SIM, "*.py")):
    named |= set(re.findall(r'reads\("(\w+)", "(\w+)"\)', open(path).read()))
  assert len(named) >= 5
  for name, value in named:
    assert value in CHOICES[name], (name, value)
  assert set(CHOICES) == {f.name for f in dataclasses.fields(Model)}


def test_an_old_calibration_manifest_reads_as_it_ran(tmp_path):
  """A calibration folder written before the fast physics and the circling joiner existed:
  its fields read with what that code did (MJX's own step, no margin, XLA's camera, joiners
  moving straight out), not with today's defaults."""
  folder = tmp_path / "old"
  folder.mkdir()
  shutil.copy(os.path.join(DATA, "calibration-before-the-fast-physics.json"),
              folder / "calibration.json")
  config = cal.recorded_config(str(folder))
  for name, value in PHYSICS_BEFORE_ITS_FIELD.items():
    assert getattr(config.physics, name) == value, name
  assert (config.physics.substeps, config.physics.solver_iterations) == (5, 1)
  assert config.physics != Physics()
  for variant in config.variants:
    for name, value in MODEL_BEFORE_ITS_FIELD.items():
      assert getattr(variant.model, name) == value
  assert config.params.v_max == 0.075 and config.params.prey_distance_between == "rims"
  assert [v.name for v in config.variants] == ["defaults", "camera_distance_noise=0",
                                               "joiner_give_up=lost"]
  # the same reading serves the manifest check: the folder is claimed by its own record
  with open(folder / "calibration.json") as f:
    cal.own_folder(str(folder / "calibration.json"), json.load(f))


def test_the_recorded_scenes_run_at_the_recorded_physics(tmp_path, monkeypatch):
  folder = tmp_path / "old"
  folder.mkdir()
  shutil.copy(os.path.join(DATA, "calibration-before-the-fast-physics.json"),
              folder / "calibration.json")
  asked = []
  monkeypatch.setattr(sys.modules["swarmjax.calibration.scenes"], "scenes",
                      lambda params, physics, seeds: asked.append((params, physics))
                      or {"B1": (1, 0, 0), "B2": (1, 0, 0)})
  measured = cal.recorded_scenes(str(folder), {"defaults", "camera_distance_noise=0"}, 2)
  assert set(measured) == {"defaults", "camera_distance_noise=0"}
  assert len(asked) == 2 and all(p.mass_matrix == "recomputed" for _, p in asked)
  assert {params.camera_distance_noise for params, _ in asked} == {0.0, 0.02}
