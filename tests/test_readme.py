"""Every `swarmjax` command of the README runs as written from a fresh clone: each one parses,
each sweep passes the checks a sweep makes before any compute with its own --out (the committed
folders must not block it), `check` runs as written (and finds the problem the README names, where
it names one), the folders of `compare` and `calibrate --from-sweep` exist, and the snapshot runs
at a few steps."""

import os
import re
import shlex

import pytest

from swarmjax import cli
from swarmjax.runs import storage

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
with open(os.path.join(ROOT, "README.md")) as f:
  README = f.read()


def commands() -> list:
  """argv lists of the `swarmjax ...` commands in the README's bash blocks and inline code."""
  found = []
  for block in re.findall(r"```bash\n(.*?)```", README, re.S):
    for line in block.splitlines():
      for part in line.split("#")[0].split("&&"):
        found.append(part.strip())
  found += [" ".join(c.split()) for c in re.findall(r"`(swarmjax [^`]+)`", README)]
  argvs = [shlex.split(c)[1:] for c in found if c.startswith("swarmjax ")]
  return [a for a in dict.fromkeys(map(tuple, argvs)) if "--help" not in a]


COMMANDS = commands()
# Folders the README shows with a problem that `check` must find (tests/test_check.py names it).
CHECK_FINDS_A_PROBLEM = set()


def test_the_readme_has_the_commands_this_test_expects():
  kinds = {argv[0] for argv in COMMANDS if argv}
  assert {"sweep", "report", "check", "snapshot", "calibrate"} <= kinds, kinds
  assert len(COMMANDS) >= 10


@pytest.mark.parametrize("argv", COMMANDS, ids=" ".join)
def test_each_readme_command_parses_and_passes_its_checks(argv, monkeypatch):
  monkeypatch.chdir(ROOT)
  args = cli.build_parser().parse_args(list(argv))
  if args.command == "sweep":
    config = cli.sweep_config(args)
    storage.check_out_dir(args.out, config, args.overwrite)  # what a fresh clone would refuse
  elif args.command in ("report", "check"):
    assert os.path.isdir(args.dir), f"{args.dir} is not in the repository"
    if args.command == "check":
      assert cli.main(list(argv)) == (1 if args.dir in CHECK_FINDS_A_PROBLEM else 0)
  elif args.command == "compare":
    assert os.path.isdir(args.a) and os.path.isdir(args.b), f"{argv} names a missing folder"
  elif args.command == "calibrate" and args.score_only:
    assert os.path.isdir(args.out), f"{args.out} is not in the repository"
  elif args.command == "replay":
    assert os.path.isdir(args.dir), f"{args.dir} is not in the repository"
  elif args.command == "calibrate" and args.from_sweep:
    assert os.path.isdir(args.from_sweep), f"{args.from_sweep} is not in the repository"


@pytest.mark.slow
def test_the_readme_snapshot_runs_at_a_few_steps(tmp_path, monkeypatch):
  monkeypatch.chdir(ROOT)
  argv = next(list(a) for a in COMMANDS if a[0] == "snapshot" and "--out" in a)
  out = str(tmp_path / "trial.png")
  assert cli.main(argv + ["--steps", "20", "--out", out]) == 0
  assert os.path.exists(out) and os.path.exists(out[:-4] + "-timeline.png")


def test_nothing_a_user_needs_lives_outside_the_repository():
  docs = [os.path.join(ROOT, "README.md")] + [
      os.path.join(ROOT, "docs", name) for name in os.listdir(os.path.join(ROOT, "docs"))]
  for path in docs:
    with open(path) as f:
      assert "../shared" not in f.read(), path


@pytest.mark.slow
def test_the_readme_replay_gets_the_committed_row_back(monkeypatch, capsys):
  monkeypatch.chdir(ROOT)
  argv = next(list(a) for a in COMMANDS if a[0] == "replay")
  assert cli.main(argv) == 0
  assert "the same to the bit" in capsys.readouterr().out


@pytest.mark.slow
def test_the_readme_python_snippet_runs():
  snippet = re.findall(r"```python\n(.*?)```", README, re.S)
  assert len(snippet) == 1
  scope = {}
  exec(snippet[0], scope)  # noqa: S102  (the README's own example)
  assert len(scope["frame"]) == 16 and scope["first_model"].n_chains.shape == (16,)
