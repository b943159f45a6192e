"""benchmarks/device/queue.sh: a job file run one job after another in a session of its own,
failures counted and not stopping the queue, each job run once on a machine, and the folders
its jobs name after --out packed for the way back (no GPU, no swarmjax: shell jobs)."""

import os
import subprocess
import tarfile

SCRIPT = os.path.join(os.path.dirname(__file__), "..", "benchmarks", "device", "queue.sh")


def _call(tmp_path, jobs, wait="30", **extra_env):
  env = {**os.environ, "SWARMJAX_SKIP_SETUP": "1", "SWARMJAX_LIVE": str(tmp_path / "live"),
         "OUT": str(tmp_path / "out"), **extra_env}
  os.makedirs(tmp_path / "out", exist_ok=True)
  for name in os.listdir(tmp_path / "out"):  # the device empties $OUT before each call
    os.remove(tmp_path / "out" / name)
  return subprocess.run(["bash", SCRIPT, wait, "abc", str(jobs)], cwd=tmp_path, env=env,
                        capture_output=True, text=True, timeout=60)


def test_the_queue_runs_each_job_once_counts_failures_and_packs_the_out_folders(tmp_path):
  jobs = tmp_path / "jobs"
  jobs.write_text("# a comment\n\n"
                  "mkdir -p results/q && echo one > results/q/a  # --out results/q\n"
                  "false\n"
                  "echo three > results/q/c\n")
  run = _call(tmp_path, jobs)
  assert "queue started: 3 jobs, 0 done before" in run.stdout, run.stdout + run.stderr
  assert "queue ended (1 jobs failed)" in run.stdout, run.stdout + run.stderr
  log = (tmp_path / "out" / "queue.log").read_text()
  assert "== rc 1" in log and log.count("== ") == 4  # three jobs and the failure
  with tarfile.open(tmp_path / "out" / "queue.tgz") as packed:
    assert sorted(m.name for m in packed.getmembers() if m.isfile()) == [
        "results/q/a", "results/q/c"]
  # A later call on the same machine runs only the jobs added since.
  jobs.write_text(jobs.read_text() + "echo four > results/q/d\n")
  again = _call(tmp_path, jobs)
  assert "queue started: 4 jobs, 3 done before" in again.stdout, again.stdout + again.stderr
  log = (tmp_path / "out" / "queue.log").read_text()
  assert log.count("mkdir -p results/q") == 1 and "echo four" in log
  assert (tmp_path / "live" / "results" / "q" / "d").read_text() == "four\n"


def test_a_call_that_finds_the_queue_running_waits_for_it_and_hands_it_new_jobs(tmp_path):
  jobs = tmp_path / "jobs"
  jobs.write_text("sleep 4\n")
  first = _call(tmp_path, jobs, wait="1")
  assert "queue started: 1 jobs" in first.stdout and "still running after 1 s" in first.stdout, \
      first.stdout + first.stderr
  assert not (tmp_path / "out" / "queue.tgz").exists()  # no --out folder written yet
  jobs.write_text("sleep 4\nmkdir -p results/r && echo two > results/r/b  # --out=results/r\n")
  again = _call(tmp_path, jobs)
  assert "queue already running on this warm machine: 0 of 2 jobs done" in again.stdout, \
      again.stdout + again.stderr
  assert "queue ended (0 jobs failed)" in again.stdout
  assert (tmp_path / "live" / "results" / "r" / "b").read_text() == "two\n"
  with tarfile.open(tmp_path / "out" / "queue.tgz") as packed:
    assert [m.name for m in packed.getmembers() if m.isfile()] == ["results/r/b"]


def test_an_archive_past_the_part_size_comes_back_in_parts_that_join_to_it(tmp_path):
  jobs = tmp_path / "jobs"
  jobs.write_text("mkdir -p results/big && head -c 2500000 /dev/urandom > results/big/x"
                  "  # --out results/big\n")
  run = _call(tmp_path, jobs, QUEUE_PART_MIB="1")
  assert "queue ended (0 jobs failed)" in run.stdout, run.stdout + run.stderr
  parts = sorted(n for n in os.listdir(tmp_path / "out") if n.startswith("queue.tgz"))
  assert parts == ["queue.tgz.part-00", "queue.tgz.part-01", "queue.tgz.part-02"]
  joined = tmp_path / "joined.tgz"
  joined.write_bytes(b"".join((tmp_path / "out" / n).read_bytes() for n in parts))
  with tarfile.open(joined) as packed:
    assert packed.extractfile("results/big/x").read() == (
        tmp_path / "live" / "results" / "big" / "x").read_bytes()
