"""The sweep runner: every setup of a design (swarmjax.design) over its probability grid and
seeds, one compile per scene, trials in chunks sharded over all visible devices, resumable (the
folder's format: swarmjax.storage). A first Ctrl-C stops after the running chunk; a killed run
loses at most the chunks in flight."""

import contextlib
import json
import math
import os
import shutil
import signal
import socket
import sys
import threading
import time
from typing import Optional

import jax
import numpy as np
import pandas as pd

from swarmjax import config as cfg
from swarmjax.batch import compiled_batch, outcome_frame, validate_batch
from swarmjax.config import Params, Physics
from swarmjax.design import SetupSpec, SweepConfig
from swarmjax.knobs import knobs
from swarmjax.storage import check_out_dir, clear_sweep, git_commit, metadata, read_metadata, \
  read_trials, write_csv, write_json, write_parquet
from swarmjax.summary import summarize



def auto_chunk(n_robots: int, params: Params, physics: Physics, n_devices: int) -> int:
  """Trials per compiled batch: what fits half the device memory, capped for latency and the
  CPU. A batch holds whole chunks of the setups of one scene (``_batches``)."""
  device = jax.devices()[0]
  try:
    memory = device.memory_stats()["bytes_limit"]
  except (AttributeError, KeyError, TypeError):
    memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
  n_obj = n_robots + 2
  per_trial = 256 * 1024  # bytes, generous
  if physics.resolved_camera(device.platform) == "xla":  # its (rays x objects) grids
    per_trial += 8 * n_robots * params.camera_bins * n_obj * 4
  # On a GPU, 32,768: the rate grows with the batch up to there and no further (H100, 10 robots:
  # 1,002 / 1,204 / 1,271 trials/s at 8,192 / 16,384 / 32,768, and 1,491 against 1,492 at 65,536
  # with 4 substeps; benchmarks/NOTES.md, "The batch, again"), so the 3 x 10,000 trials of a
  # scene's three strategies in the full design run as one batch.
  cap = 32_768 if device.platform == "gpu" else 128
  fit = int(0.5 * memory / per_trial)
  per_device = max(1, min(cap, fit))
  return per_device * n_devices


def even_chunks(n_trials: int, max_chunk: int, multiple: int) -> int:
  """Chunk size that splits ``n_trials`` into near-equal parts, a multiple of ``multiple``."""
  parts = math.ceil(n_trials / max_chunk)
  size = math.ceil(n_trials / parts)
  return math.ceil(size / multiple) * multiple


class Progress:
  """One line per update: trials done, trials/s and ETA over the whole sweep."""

  def __init__(self, total: int, stream=None, enabled: bool = True, compiles: int = 0):
    self.total, self.done, self.enabled = total, 0, enabled
    self.stream = sys.stderr if stream is None else stream
    self.run_trials, self.run_seconds = 0, 0.0
    self.compiles_left, self.compile_times = compiles, []

  def skip(self, n: int):
    self.done += n

  def compiled(self, seconds: Optional[float]):
    """A program is ready: compiled in ``seconds``, or None when an earlier one served."""
    self.compiles_left = max(self.compiles_left - 1, 0)
    if seconds is not None:
      self.compile_times.append(seconds)

  def update(self, label: str, n: int, seconds: float):
    self.done += n
    self.run_trials += n
    self.run_seconds += seconds
    if not self.enabled:
      return
    rate = self.run_trials / max(self.run_seconds, 1e-9)
    eta = (self.total - self.done) / rate if rate > 0 else float("inf")
    if self.compiles_left:  # the compiles still to come, at the mean of those so far
      eta += self.compiles_left * float(np.mean(self.compile_times or [0.0]))
    width = 30
    filled = int(width * self.done / max(self.total, 1))
    bar = "#" * filled + "-" * (width - filled)
    print(f"[{bar}] {self.done}/{self.total} trials  {rate:8.1f} trials/s  "
          f"ETA {_clock(eta)}  ({label})", file=self.stream, flush=True)

  def note(self, text: str):
    if self.enabled:
      print(text, file=self.stream, flush=True)


def _clock(seconds: float) -> str:
  if not math.isfinite(seconds):
    return "--:--:--"
  seconds = int(round(seconds))
  return f"{seconds // 3600:d}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class Deadline:
  """Stops a sweep between chunks once the next one would end past ``limit`` seconds after the
  start, judging by the last chunk's run time and, before a setup's first chunk, its compile
  time as well (``None``: no limit)."""

  def __init__(self, limit: Optional[float]):
    self.limit, self.start = limit, time.monotonic()
    self.last_run, self.last_compile = 0.0, 0.0
    self.reached = False
    self.interrupted = False  # Ctrl-C: stop before the next chunk

  def allows(self, needs_compile: bool) -> bool:
    if self.interrupted:
      return False
    if self.limit is None:
      return True
    expected = self.last_run + (self.last_compile if needs_compile else 0.0)
    self.reached = time.monotonic() - self.start + expected > self.limit
    return not self.reached


def run_sweep(config: SweepConfig, out_dir: str, overwrite: bool = False,
              chunk: Optional[int] = None, progress: bool = True, report: bool = True,
              time_limit: Optional[float] = None) -> dict:
  """Runs (or resumes) a sweep into ``out_dir``. Returns timings per setup.

  ``time_limit`` (seconds): stop cleanly between chunks before the next would end past it (see
  ``Deadline``); the same call again carries on.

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
    return _run_locked(config, out_dir, chunk, progress, report, time_limit, deadline, process,
                       n_processes)


def _run_locked(config, out_dir, chunk, progress, report, time_limit, deadline, process,
                n_processes) -> dict:
  manifest = os.path.join(out_dir, "sweep.json")
  if not os.path.exists(manifest):
    write_json(metadata(config), manifest)

  devices = jax.local_devices()
  mesh = jax.sharding.Mesh(np.array(devices), ("trials",))
  shard = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("trials"))
  replicate = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec())
  trials = config.trials()
  specs = config.setups()
  share = len(trials) if n_processes == 1 else None
  to_compile = {spec.setup().scene() for spec in specs
                if not os.path.exists(os.path.join(out_dir, f"{spec.setup_id}.parquet"))}
  bar = Progress(len(specs) * share if share else 0, enabled=progress,
                 compiles=len(to_compile))
  who = f"process {process} of {n_processes}, " if n_processes > 1 else ""
  bar.note(f"swarmjax sweep: {cfg.count(len(specs), 'setup')} x {cfg.count(len(trials), 'trial')}, "
           f"{cfg.count(config.steps, 'step')}, "
           f"{who}on {len(devices)} {devices[0].platform} device(s) -> {out_dir}")
  timings = {}
  for group in _scene_groups(specs):
    pending = []
    for spec in group:
      if _merge_if_complete(spec, config, out_dir):
        bar.skip(len(trials) if share else 0)
      else:
        pending.append(spec)
    if pending:
      timings.update(_run_scene(pending, config, trials, out_dir, chunk, devices, shard,
                                replicate, bar, process, n_processes, deadline))
    if deadline.interrupted:
      bar.note(f"interrupted: {bar.done}/{bar.total} trials are kept in {out_dir}; run the same "
               "command again to carry on")
      return timings
    if deadline.reached:
      bar.note(f"stopped before the time limit of {time_limit:g} s: {bar.done}/{bar.total} "
               "trials done; run the same command again to carry on")
      return timings
  incomplete = [s.setup_id for s in specs
                if not os.path.exists(os.path.join(out_dir, f"{s.setup_id}.parquet"))
                and not _merge_if_complete(s, config, out_dir)]
  if incomplete:
    bar.note(f"{cfg.count(len(incomplete), 'setup')} wait for other processes' chunks; the last "
             "process to finish writes the summary")
    return timings
  table = read_trials(out_dir)
  write_csv(summarize(table), os.path.join(out_dir, "summary.csv"), metadata(config))
  if report:
    from swarmjax.report import write_report
    write_report(out_dir)
  return timings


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
  """The first Ctrl-C lets the running chunk finish and be written, then the sweep stops; a
  second one stops at once (KeyboardInterrupt)."""
  if threading.current_thread() is not threading.main_thread():
    yield
    return

  def first(signum, frame):
    deadline.interrupted = True
    signal.signal(signal.SIGINT, signal.default_int_handler)
    print("\nCtrl-C: stopping after the running chunk (Ctrl-C again to stop at once)",
          file=sys.stderr, flush=True)

  previous = signal.signal(signal.SIGINT, first)
  try:
    yield
  finally:
    signal.signal(signal.SIGINT, previous)


def _chunk_plan(chunk_dir: str, size: int) -> int:
  """The chunk size of a setup, fixed by whichever process (or run) starts the setup first, so
  that resumed runs and other processes cut the trials the same way. The plan is written beside
  its path and hard-linked into place, so another process (here, or merging the chunks) sees it
  whole or not at all."""
  path = os.path.join(chunk_dir, "plan.json")
  tmp = f"{path}.tmp-{os.getpid()}"
  with open(tmp, "w") as f:
    json.dump({"chunk": size}, f)
  try:
    os.link(tmp, path)  # fails if the plan exists: the first process's plan stands
  except FileExistsError:
    with open(path) as f:
      return int(json.load(f)["chunk"])
  finally:
    os.remove(tmp)
  return size


def _chunk_paths(chunk_dir: str, n_trials: int, size: int) -> list:
  return [os.path.join(chunk_dir, f"{k:05d}.parquet") for k in range(math.ceil(n_trials / size))]


def _scene_groups(specs) -> list:
  """The setups of one scene (its strategies, which reach the program as data) together, each
  group in the order of its first setup."""
  groups = {}
  for spec in specs:
    groups.setdefault(spec.setup().scene(), []).append(spec)
  return list(groups.values())


def _batches(plans, cap: int) -> list:
  """Lists of (spec, size, path, k): the chunks still to run of a scene's setups, packed into
  batches of at most ``cap`` trials (a chunk bigger than ``cap`` runs alone): round r takes the
  r-th chunk still to run of each setup. Which chunks share a batch changes no trial
  (tests/test_sweep.py), so a resumed sweep may pack what is left otherwise. ``plans``: (spec,
  chunk size, chunk paths, chunk indices to run) a setup."""
  batches = []
  for r in range(max((len(todo) for *_, todo in plans), default=0)):
    batch, total = [], 0
    for spec, size, paths, todo in plans:
      if r >= len(todo):
        continue
      if batch and total + size > cap:
        batches.append(batch)
        batch, total = [], 0
      batch.append((spec, size, paths[todo[r]], todo[r]))
      total += size
    batches.append(batch)
  return batches


def _run_scene(specs, config, trials, out_dir, chunk, devices, shard, replicate, bar, process,
               n_processes, deadline) -> dict:
  """Runs the chunks of ``specs`` (setups of one scene) that this process owns and lacks, in
  batches of whole chunks (``_batches``), and merges each setup whose chunks are all written.
  Returns timings per setup, a batch's compile and run time shared by its trials."""
  setup = specs[0].setup()
  n_dev = len(devices)
  cap = chunk or auto_chunk(setup.n_robots, config.params, config.physics, n_dev)
  plans, timings = [], {}
  for spec in specs:
    chunk_dir = os.path.join(out_dir, ".chunks", spec.setup_id)
    os.makedirs(chunk_dir, exist_ok=True)
    size = _chunk_plan(chunk_dir, even_chunks(len(trials), cap, n_dev))
    if size % n_dev:
      raise ValueError(f"{spec.setup_id} was started with chunks of {size} trials, which {n_dev} "
                       "devices cannot share evenly; resume it on a device count that divides it")
    paths = _chunk_paths(chunk_dir, len(trials), size)
    mine = [k for k in range(len(paths)) if k % n_processes == process]
    todo = [k for k in mine if not os.path.exists(paths[k])]
    if n_processes == 1:
      bar.skip(sum(min(size, len(trials) - k * size) for k in mine if k not in todo))
    else:
      bar.total += sum(min(size, len(trials) - k * size) for k in todo)
    plans.append((spec, size, paths, todo))
    timings[spec.setup_id] = {"chunk": size, "compile_s": 0.0, "run_s": 0.0}
  batches, started = _batches(plans, cap), set()
  if batches:
    commit = git_commit()
    mjx_model, fn = compiled_batch(setup, config.params, config.physics, int(config.steps))
    mjx_model = jax.device_put(mjx_model, replicate)
  for batch in batches:
    total = sum(size for _, size, _, _ in batch)
    key = (setup.scene(), config.params, config.physics, int(config.steps), total,
           tuple(devices))
    compiled = _EXECUTABLES.get(key)
    if not deadline.allows(needs_compile=compiled is None):
      return timings
    rows = [trials.iloc[k * size:(k + 1) * size] for _, size, _, k in batch]
    padded = pd.concat([r if len(r) == size else pd.concat([r, r.iloc[[-1] * (size - len(r))]])
                        for r, (_, size, _, _) in zip(rows, batch)])
    strategies = np.repeat([spec.strategy for spec, *_ in batch], [size for _, size, *_ in batch])
    seeds, p_ec, p_ce = validate_batch(setup, config.params, padded["seed"].to_numpy(),
                                       padded["p_expl_chain"].to_numpy(),
                                       padded["p_chain_expl"].to_numpy(), config.steps)
    args = [jax.device_put(x, shard) for x in
            (seeds, knobs(strategies, config.model, p_ec, p_ce))]
    first = [spec.setup_id for spec, *_ in batch if spec.setup_id not in started]
    started.update(first)
    compile_s = 0.0
    if compiled is None:
      t0 = time.perf_counter()
      compiled = _EXECUTABLES[key] = fn.lower(mjx_model, *args).compile()
      compile_s = deadline.last_compile = time.perf_counter() - t0
      bar.compiled(compile_s)
      bar.note(f"compiled {' + '.join(spec.setup_id for spec, *_ in batch)} in {compile_s:.1f} s "
               f"(batches of {total} trials)")
    else:
      if batch is batches[0]:
        bar.compiled(None)
      if first:
        bar.note(f"{' + '.join(first)} run(s) the program compiled for its scene already")
    t0 = time.perf_counter()
    outcome, _ = compiled(mjx_model, *args)
    outcome = jax.tree_util.tree_map(np.asarray, outcome)
    seconds = deadline.last_run = time.perf_counter() - t0
    start = 0
    for (spec, size, path, k), part in zip(batch, rows):
      share = size / total
      mine = jax.tree_util.tree_map(lambda x: x[start:start + len(part)], outcome)
      start += size
      timing = timings[spec.setup_id]
      timing["compile_s"] += compile_s * share
      timing["run_s"] += seconds * share
      write_parquet(_frame(spec, config, part, mine), path, metadata(
          config, setup_id=spec.setup_id, chunk=k, compile_s=compile_s * share,
          run_s=seconds * share, devices=[f"{n_dev} x {devices[0].device_kind}"],
          commits=[commit]))
      bar.update(spec.setup_id, len(part), seconds * share)
  for spec in specs:
    _merge_if_complete(spec, config, out_dir)
  return timings


# Compiled programs of this process by scene, parameters, horizon, batch size and devices: the
# setups of one scene (its strategies) share one, since the strategy comes in as data.
_EXECUTABLES = {}


def _union(lists) -> list:
  return sorted({x for items in lists for x in items})


def _merge_if_complete(spec, config, out_dir) -> bool:
  """Merges a setup's chunks into its table once all exist; True if the table exists."""
  final = os.path.join(out_dir, f"{spec.setup_id}.parquet")
  chunk_dir = os.path.join(out_dir, ".chunks", spec.setup_id)
  if os.path.exists(final):
    # Chunks beside a finished table are stale: left by a run stopped between merging and
    # cleaning up, or by a copy of the folder unpacked over an older one.
    _remove_chunks(chunk_dir)
    return True
  plan = os.path.join(chunk_dir, "plan.json")
  if not os.path.exists(plan):
    return False
  with open(plan) as f:
    size = int(json.load(f)["chunk"])
  paths = _chunk_paths(chunk_dir, len(config.trials()), size)
  if not all(os.path.exists(p) for p in paths):
    return False
  metas = [read_metadata(p) for p in paths]
  merged = pd.concat([pd.read_parquet(p) for p in paths], ignore_index=True)
  write_parquet(merged, final, metadata(
      config, setup_id=spec.setup_id, chunk=size,
      compile_s=max(m["compile_s"] for m in metas), run_s=sum(m["run_s"] for m in metas),
      devices=_union(m.get("devices", []) for m in metas),
      commits=_union(m.get("commits", []) for m in metas)))
  _remove_chunks(chunk_dir)
  return True


def _remove_chunks(chunk_dir: str) -> None:
  """Removes a setup's chunk folder, and ``.chunks`` once no setup is in progress."""
  if not os.path.isdir(chunk_dir):
    return
  shutil.rmtree(chunk_dir, ignore_errors=True)
  try:
    os.rmdir(os.path.dirname(chunk_dir))
  except OSError:
    pass  # other setups still in progress


def _frame(spec: SetupSpec, config: SweepConfig, rows: pd.DataFrame, outcome) -> pd.DataFrame:
  return outcome_frame(spec.setup(), rows["seed"].to_numpy(), rows["p_expl_chain"].to_numpy(),
                       rows["p_chain_expl"].to_numpy(), outcome, prey_label_cm=spec.prey_label_cm,
                       experiment=spec.experiment)
