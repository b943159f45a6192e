"""The snapshot command draws a trial: one panel per requested time, written as a PNG."""

import matplotlib.image
import pytest

from swarmjax.cli import main

# MJX rollouts and their compiles: the quick subset (-m "not slow") leaves them out.
pytestmark = pytest.mark.slow


def test_snapshot_writes_a_png_with_the_panels(tmp_path, capsys):
  path = tmp_path / "trial.png"
  assert main(["snapshot", "--strategy", "aligning", "--robots", "3", "--steps", "20",
               "--panels", "3", "--prey-distance", "150", "--out", str(path)]) == 0
  image = matplotlib.image.imread(path)
  height, width = image.shape[:2]
  assert width > 2.5 * height  # three panels side by side
  assert "chains" in capsys.readouterr().out
  timeline = matplotlib.image.imread(tmp_path / "trial-timeline.png")
  assert timeline.shape[1] > timeline.shape[0]  # the diagnostics over time, beside it


def test_snapshot_refuses_bad_input(tmp_path, capsys):
  path = tmp_path / "never.png"
  assert main(["snapshot", "--robots", "0", "--out", str(path)]) == 2
  assert "n_robots" in capsys.readouterr().err and not path.exists()
  assert main(["snapshot", "--prey-distance", "-5", "--out", str(path)]) == 2
  assert "-5 cm" in capsys.readouterr().err and not path.exists()  # in the unit typed
