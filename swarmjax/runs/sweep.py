"""The sweep runner: every setup of a design (swarmjax.runs.design) over its probability grid
and seeds, one task of the chunk runner (swarmjax.runs.chunks) a setup, one compile per scene,
trials sharded over all visible devices, resumable (the folder's format: swarmjax.runs.storage).
A first Ctrl-C stops after the running batch; a killed run loses at most the batch in flight."""

import collections
import contextlib
import dataclasses
import json
import os
import signal
import socket
import sys
import threading
from typing import Optional

import jax
import pandas as pd

from swarmjax.analysis.summary import summarize
from swarmjax.checks import count
from swarmjax.runs.chunks import (
  SEGMENT_STEPS,
  Deadline,
  Progress,
  Task,
  chunks_done,
  planned_size,
  program_groups,
  read_chunks,
  remove_chunks,
  run_tasks,
)
from swarmjax.runs.design import SetupSpec, SweepConfig
from swarmjax.runs.frames import outcome_frame
from swarmjax.runs.storage import (
  check_out_dir,
  clear_sweep,
  metadata,
  read_trials,
  write_csv,
  write_json,
  write_parquet,
)


def run_sweep(config: SweepConfig, out_dir: str, overwrite: bool = False,
              chunk: Optional[int] = None, progress: bool = True, report: bool = True,
              time_limit: Optional[float] = None, batch: Optional[int] = None,
              shard: Optional[dict] = None, segment: int = SEGMENT_STEPS) -> str:
  """Runs (or resumes) a sweep into ``out_dir``. Returns how it ended, one of STATUSES:
  "complete" (every table, the summary and the report written), "interrupted" (Ctrl-C),
  "time_limit" (stopped before ``time_limit``), or "waiting" (this process's share is done, other
  processes' chunks are not).

  ``time_limit`` (seconds): stop cleanly between chunks before the next would end past it (see
  ``Deadline``); the same call again carries on. ``chunk``: trials per chunk (a file, the unit
  of resuming); ``batch``: trials per compiled batch (``chunks.auto_batch``), which fixes a
  trial's numbers on a device. ``shard``: recorded in the manifest of a shard's folder (its
  index and count and the seeds of the whole design, ``SweepConfig.shard``) for
  ``swarmjax merge``.

  Under ``jax.distributed`` (several processes, see ``swarmjax.cli``), process ``p`` of ``P`` runs
  the chunks ``k`` with ``k % P == p`` on its own devices; whichever process finds a setup's
  chunks complete merges them, and the summary and report are written once every setup is.
  """
  process, n_processes = jax.process_index(), jax.process_count()
  if chunk is not None and chunk < 1:
    raise ValueError(f"chunk must be >= 1, got {chunk}")
  if time_limit is not None and not time_limit >= 0:
    raise ValueError(f"time limit must be >= 0 seconds, got {time_limit}")
  if overwrite and n_processes > 1:
    raise ValueError("--overwrite cannot be combined with several processes: clear the folder "
                     "with one process first")
  check_out_dir(out_dir, config, overwrite)
  deadline = Deadline(time_limit)
  os.makedirs(out_dir, exist_ok=True)
  with _lock(out_dir, n_processes), _interruptible(deadline):
    if overwrite:
      clear_sweep(out_dir)
    return _run_locked(config, out_dir, chunk, batch, progress, report, time_limit, deadline,
                       process, n_processes, shard, segment)


STATUSES = ("complete", "interrupted", "time_limit", "waiting")


def _run_locked(config, out_dir, chunk, batch, progress, report, time_limit, deadline, process,
                n_processes, shard, segment) -> str:
  manifest = os.path.join(out_dir, "sweep.json")
  if not os.path.exists(manifest):
    write_json(metadata(config, **({"shard": shard} if shard else {})), manifest)
  devices = jax.local_devices()
  trials = config.trials()
  specs = config.setups()
  # The batch follows the whole design (every shard's seeds, every setup of a program), never
  # what is left to run: a resumed run or a shard compiles the first unsharded run's batch.
  per_setup = len(trials) // len(config.seeds) * len(shard["design_seeds"] if shard
                                                      else config.seeds)
  tasks = {spec.setup_id: _task(spec, config, trials, out_dir) for spec in specs}
  programs = collections.Counter(task.program for task in tasks.values())  # program_groups' key
  tasks = {name: dataclasses.replace(task, program_trials=per_setup * programs[task.program])
           for name, task in tasks.items()}
  share = len(trials) if n_processes == 1 else None
  to_compile = {spec.setup().scene() for spec in specs
                if not os.path.exists(os.path.join(out_dir, f"{spec.setup_id}.parquet"))}
  bar = Progress(len(specs) * share if share else 0, enabled=progress,
                 compiles=len(to_compile))
  who = f"process {process} of {n_processes}, " if n_processes > 1 else ""
  bar.note(f"swarmjax sweep: {count(len(specs), 'setup')} x {count(len(trials), 'trial')}, "
           f"{count(config.steps, 'step')}, "
           f"{who}on {len(devices)} {devices[0].platform} device(s) -> {out_dir}")
  for group in program_groups(tasks.values()):
    pending = []
    for task in group:
      if _merge_if_complete(task, config, out_dir):
        bar.skip(len(trials) if share else 0)
      else:
        pending.append(task)
    if pending:
      run_tasks(pending, config.physics, config.steps, bar, deadline, chunk, process,
                n_processes, batch, segment)
      for task in pending:
        _merge_if_complete(task, config, out_dir)
    if deadline.interrupted:
      bar.note(f"interrupted: {bar.done}/{bar.total} trials are kept in {out_dir}; run the same "
               "command again to carry on")
      return "interrupted"
    if deadline.reached:
      bar.note(f"stopped before the time limit of {time_limit:g} s: {bar.done}/{bar.total} "
               "trials done; run the same command again to carry on")
      return "time_limit"
  incomplete = [name for name, task in tasks.items()
                if not _merge_if_complete(task, config, out_dir)]
  if incomplete:
    bar.note(f"{count(len(incomplete), 'setup')} wait for other processes' chunks; the last "
             "process to finish writes the summary")
    return "waiting"
  table = read_trials(out_dir)
  write_csv(summarize(table), os.path.join(out_dir, "summary.csv"), metadata(config))
  if report:
    from swarmjax.analysis.report import write_report
    write_report(out_dir)
  return "complete"


LOCK = ".lock"


@contextlib.contextmanager
def _lock(out_dir: str, n_processes: int):
  """Holds ``out_dir/.lock`` (pid and host of this sweep) while a single-process sweep writes
  there. A lock whose process is gone from this host is taken over; any other is refused.
  Processes of one jax.distributed sweep share the folder by design and take no lock."""
  if n_processes > 1:
    yield
    return
  path = os.path.join(out_dir, LOCK)
  mine = {"pid": os.getpid(), "host": socket.gethostname()}
  for _ in range(2):
    try:
      fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL)
    except FileExistsError:
      try:
        with open(path) as f:
          owner = json.load(f)
      except (OSError, ValueError):
        owner = {}
      if owner.get("host") == mine["host"] and not _alive(owner.get("pid")):
        os.remove(path)  # stale: left by a sweep that was killed
        continue
      raise ValueError(f"{out_dir!r} is being written by another sweep (pid {owner.get('pid')} "
                       f"on {owner.get('host')}; lock file {path}); wait for it to end, or "
                       "remove the lock file if that process is gone") from None
    with os.fdopen(fd, "w") as f:
      json.dump(mine, f)
    break
  try:
    yield
  finally:
    os.remove(path)


def _alive(pid) -> bool:
  try:
    os.kill(int(pid), 0)
  except (OSError, TypeError, ValueError):
    return False
  return True


@contextlib.contextmanager
def _interruptible(deadline: Deadline):
  """The first Ctrl-C lets the running batch finish and be written, then the sweep stops; a
  second one ends the process at once (exit status 130): the batch in flight is lost, every
  file written before it stays whole (each is written atomically), and the lock it leaves is
  taken over by the next run on this host."""
  if threading.current_thread() is not threading.main_thread():
    yield
    return

  def second(signum, frame):
    print("\nCtrl-C again: stopped at once; what was finished is kept", file=sys.stderr,
          flush=True)
    os._exit(130)  # a compiled batch in flight cannot be interrupted from Python

  def first(signum, frame):
    deadline.interrupted = True
    signal.signal(signal.SIGINT, second)
    print("\nCtrl-C: stopping after the running batch (Ctrl-C again to stop at once)",
          file=sys.stderr, flush=True)

  previous = signal.signal(signal.SIGINT, first)
  try:
    yield
  finally:
    if not deadline.interrupted:  # after a first Ctrl-C a second still stops at once, also
      signal.signal(signal.SIGINT, previous)  # while the process winds down


def _task(spec: SetupSpec, config: SweepConfig, trials: pd.DataFrame, out_dir: str) -> Task:
  """The chunk runner's task of one setup: its trials, one strategy, the sweep's model."""
  setup = spec.setup()

  def frame(rows, outcome):
    return outcome_frame(setup, rows["seed"].to_numpy(), rows["p_expl_chain"].to_numpy(),
                         rows["p_chain_expl"].to_numpy(), outcome,
                         prey_label_cm=spec.prey_label_cm, experiment=spec.experiment,
                         failure_rate=spec.failure_rate)

  return Task(name=spec.setup_id, setup=setup, params=config.params,
              rows=trials.assign(strategy=spec.strategy, variant="",
                                 failure_rate=spec.failure_rate), models={"": config.model},
              chunk_dir=os.path.join(out_dir, ".chunks", spec.setup_id), frame=frame,
              meta=metadata(config, setup_id=spec.setup_id))


def _union(lists) -> list:
  return sorted({x for items in lists for x in items})


def _merge_if_complete(task: Task, config: SweepConfig, out_dir: str) -> bool:
  """Merges a setup's chunks into its table once all exist; True if the table exists."""
  final = os.path.join(out_dir, f"{task.name}.parquet")
  if os.path.exists(final):
    # Chunks beside a finished table are stale: left by a run stopped between merging and
    # cleaning up, or by a copy of the folder unpacked over an older one.
    remove_chunks(task.chunk_dir)
    return True
  paths = chunks_done(task)
  if paths is None:
    return False
  merged, metas = read_chunks(paths)
  write_parquet(merged, final, metadata(
      config, setup_id=task.name, chunk=planned_size(task.chunk_dir),
      chunk_batches=[m.get("batch") for m in metas],
      compile_s=max(m["compile_s"] for m in metas), run_s=sum(m["run_s"] for m in metas),
      devices=_union(m.get("devices", []) for m in metas),
      commits=_union(m.get("commits", []) for m in metas)))
  remove_chunks(task.chunk_dir)
  return True
