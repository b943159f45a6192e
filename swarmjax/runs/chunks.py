"""The one chunk runner: tables of trials made in resumable chunks, for the sweep and the
calibration alike.

A ``Task`` is one table to make: its trial rows (seed, probabilities, strategy and the model
reading each row runs), the scene and parameters that shape its program, the folder its chunks go
to and how a chunk's outcome becomes rows. ``run_tasks`` runs the chunks still missing: the
tasks of one program (scene and parameters) share one compile and run in batches of whole
chunks, each chunk written whole (atomically) as soon as its batch ends, so a killed run loses
at most the batch in flight and a rerun carries on. A task's chunk size is fixed by the run that
starts it (``plan.json``), so a resumed run cuts its trials the same way.
"""

import dataclasses
import json
import math
import os
import shutil
import time
from typing import Callable, Optional

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd

from swarmjax.runs.design import SEGMENT_STEPS
from swarmjax.runs.progress import Deadline, Progress
from swarmjax.runs.storage import git_commit, read_metadata, readable, write_parquet
from swarmjax.sim.batch import compiled_segments, validate_batch
from swarmjax.sim.knobs import knobs
from swarmjax.sim.params import Params
from swarmjax.sim.physics import Physics
from swarmjax.sim.setup import Setup


@dataclasses.dataclass(frozen=True, eq=False)
class Task:
  """One table made in chunks.

  rows: the trials in their order, with columns seed, p_expl_chain, p_chain_expl, strategy and
  variant (a key of ``models``), and failure_rate where the trials have robot failures; setup:
  the scene (strategy None: its rows choose); frame: (rows, outcome) -> the chunk's table; meta:
  JSON metadata written into every chunk (the chunk's own index, timings, devices and commit are
  added); program_trials: the trials of the whole design (every setup, every shard) that share
  this task's program, which ``fitted_batch`` sizes the batch by (None: the tasks' own rows).
  """

  name: str
  setup: Setup
  params: Params
  rows: pd.DataFrame
  models: dict
  chunk_dir: str
  frame: Callable
  meta: dict = dataclasses.field(default_factory=dict)
  program_trials: Optional[int] = None  # the whole design's trials in this task's program

  @property
  def program(self) -> tuple:
    return (self.setup.scene(), self.params)


def auto_batch(n_robots: int, params: Params, physics: Physics, n_devices: int) -> int:
  """Trials per compiled batch on this device: what fits half its memory, capped, 16 a CPU
  (a program with fewer trials takes less: ``fitted_batch``).
  Every batch of a program has one size (chunks padded up to it), because XLA compiles programs of
  other sizes differently enough to round otherwise: a trial's numbers then depend on the
  device and this size alone, never on which trials shared its batch (``swarmjax replay``)."""
  device = jax.local_devices()[0]  # under jax.distributed, jax.devices()[0] may be another's
  try:
    memory = device.memory_stats()["bytes_limit"]
  except (AttributeError, KeyError, TypeError, jax.errors.JaxRuntimeError):
    memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
  n_obj = n_robots + 2
  # Bytes a trial holds (generous): XLA counts 0.06, 0.20, 1.27 and 4.73 MiB a trial at 5, 10, 20
  # and 40 robots on a CPU (benchmarks/scaling.py; docs/performance.md), growing with the square
  # of the group (the dense mass matrix, the contact pairs, the camera's rays x objects): twice
  # that count, and at least 256 KiB.
  per_trial = max(256 * 1024, 2 * 3.1 * 1024 * n_robots**2)
  if physics.resolved_camera(device.platform) == "xla":  # its (rays x objects) grids
    per_trial += 8 * n_robots * params.camera_bins * n_obj * 4
  # On a GPU the rate grows with the batch up to 32,768 trials and no further (docs/performance.md),
  # so the three strategies' 10,000 trials of one scene run as one batch; on a CPU the rate is
  # flat from 16 trials on (5 and 10 robots, 2 cores), so padding costs little.
  cap = 32_768 if device.platform == "gpu" else 16
  fit = int(0.5 * memory // per_trial)
  per_device = max(1, min(cap, fit))
  return per_device * n_devices


def fitted_batch(n_trials: int, cap: int, n_devices: int) -> int:
  """The batch of a program whose tasks hold ``n_trials`` trials in all: ``cap`` (``auto_batch``)
  or, where they need less, the smallest power of two a device that holds its share, so that a
  small design is not padded up to a batch sized for the full grid (which on a GPU costs the
  full batch's time). ``n_trials`` counts the whole design's trials of the program (``Task.
  program_trials``), not those left to run or one shard's, so a resumed run and every shard
  compile the batch of the unsharded first run; the chunks record it (``swarmjax replay``)."""
  share = max(1, math.ceil(n_trials / n_devices))
  return min(cap, n_devices * 2 ** math.ceil(math.log2(share)))


def even_chunks(n_trials: int, max_chunk: int, multiple: int) -> int:
  """Chunk size that splits ``n_trials`` into near-equal parts, a multiple of ``multiple``."""
  parts = math.ceil(n_trials / max_chunk)
  size = math.ceil(n_trials / parts)
  return math.ceil(size / multiple) * multiple


def chunk_plan(chunk_dir: str, size: int) -> int:
  """The chunk size of a task, fixed by whichever process (or run) starts it first, so that
  resumed runs and other processes cut the trials the same way. The plan is written beside its
  path and hard-linked into place, so another process sees it whole or not at all."""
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


def usable(path: str, bar: Optional[Progress] = None) -> bool:
  """Whether a chunk exists whole; one that does not read is set aside as ``<path>.corrupt``
  (kept for a look, never read again), so that the run computes it anew."""
  if not os.path.exists(path):
    return False
  if readable(path):
    return True
  os.replace(path, f"{path}.corrupt")
  if bar is not None:
    bar.note(f"{path} cannot be read: set aside as {os.path.basename(path)}.corrupt and run again")
  return False


def planned_size(chunk_dir: str) -> Optional[int]:
  """The chunk size a task's plan fixed, or None before any run started it."""
  path = os.path.join(chunk_dir, "plan.json")
  if not os.path.exists(path):
    return None
  with open(path) as f:
    return int(json.load(f)["chunk"])


def chunk_paths(chunk_dir: str, n_trials: int, size: int) -> list:
  return [os.path.join(chunk_dir, f"{k:05d}.parquet") for k in range(math.ceil(n_trials / size))]


def program_groups(tasks) -> list:
  """The tasks of one program (scene and parameters) together, each group in the order of its
  first task."""
  groups = {}
  for task in tasks:
    groups.setdefault(task.program, []).append(task)
  return list(groups.values())


def batches(plans, cap: int) -> list:
  """Lists of (task, size, path, k): the chunks still to run of a program's tasks, in turns (the
  first chunk still to run of each task, then the second, ...), packed in that order into
  batches of at most ``cap`` trials (a chunk bigger than ``cap`` runs alone). Which chunks share
  a batch changes no trial (``auto_batch``). ``plans``: (task, chunk size, chunk paths, chunk
  indices to run) a task."""
  turns = [(task, size, paths[todo[r]], todo[r])
           for r in range(max((len(todo) for *_, todo in plans), default=0))
           for task, size, paths, todo in plans if r < len(todo)]
  out, batch, total = [], [], 0
  for chunk in turns:
    if batch and total + chunk[1] > cap:
      out.append(batch)
      batch, total = [], 0
    batch.append(chunk)
    total += chunk[1]
  return out + ([batch] if batch else [])


# Compiled programs of this process by program, physics, horizon, batch size and devices.
_EXECUTABLES = {}


class Segmented:
  """A compiled batch program that runs its trials in segments of ``segment`` steps, the carry
  kept on the device between them (``batch.compiled_segments``): the same steps as one scan,
  with a look at the clock between segments."""

  def __init__(self, setup, params, physics, steps: int, segment: int, mjx_model, seeds, k,
               shard=None):
    _, begin, advance, finish = compiled_segments(setup, params, physics, steps)
    self.lengths = [segment] * (steps // segment) + ([steps % segment] if steps % segment else [])
    self.shard = shard  # the trials' sharding over the devices, which the carry keeps
    self.begin = begin.lower(mjx_model, seeds).compile()
    carry, failed = self._placed(self.begin(mjx_model, seeds))
    t0 = jnp.int32(0)
    self.advance = {n: advance(n).lower(carry, t0, mjx_model, seeds, k).compile()
                    for n in sorted(set(self.lengths))}
    self.finish = finish.lower(carry, failed).compile()

  def _placed(self, tree):
    return tree if self.shard is None else jax.device_put(tree, self.shard)

  def __call__(self, mjx_model, seeds, k, after_segment):
    """The batch's Outcome, or None where ``after_segment(steps done, seconds)`` said stop."""
    carry, failed = self._placed(self.begin(mjx_model, seeds))
    done, steps = 0, sum(self.lengths)
    for n in self.lengths:
      t0 = time.perf_counter()
      carry = self._placed(jax.block_until_ready(
          self.advance[n](carry, jnp.int32(done), mjx_model, seeds, k)))
      done += n
      if done < steps and not after_segment(done, time.perf_counter() - t0):
        return None
    return self.finish(carry, failed)


def run_tasks(tasks, physics: Physics, steps: int, bar: Progress, deadline: Deadline,
              chunk: Optional[int] = None, process: int = 0, n_processes: int = 1,
              batch: Optional[int] = None, segment: int = SEGMENT_STEPS) -> dict:
  """Runs the chunks of ``tasks`` that this process owns (chunk k with k % n_processes ==
  process) and lacks, program by program, in batches of ``batch`` trials (default
  ``auto_batch``) that hold whole chunks of at most ``chunk`` trials (default: the batch).
  Returns timings per task name (chunk size, compile and run seconds, a batch's shared by its
  trials); each batch runs in segments of ``segment`` steps with its progress shown between
  them; stops between batches where ``deadline`` says, and inside a batch (losing it) where the
  time limit would pass before the next segment ends."""
  devices = jax.local_devices()
  mesh = jax.sharding.Mesh(np.array(devices), ("trials",))
  shard = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("trials"))
  replicate = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec())
  timings = {}
  for group in program_groups(tasks):
    timings.update(_run_program(group, physics, steps, chunk, batch, segment, devices, shard,
                                replicate, bar, deadline, process, n_processes))
    if deadline.interrupted or deadline.reached:
      break
  return timings


def _run_program(tasks, physics, steps, chunk, batch, segment, devices, shard, replicate, bar,
                 deadline, process, n_processes) -> dict:
  setup, params = tasks[0].program
  n_dev = len(devices)
  design = max((t.program_trials or 0) for t in tasks) or sum(len(t.rows) for t in tasks)
  cap = batch or fitted_batch(design, auto_batch(setup.n_robots, params, physics, n_dev), n_dev)
  if cap % n_dev:
    raise ValueError(f"a batch of {cap} trials cannot be shared evenly by {n_dev} devices")
  # A chunk holds no more than its task's trials.
  if chunk is not None and min(chunk, max(len(t.rows) for t in tasks)) > cap:
    raise ValueError(f"chunks of {chunk} trials do not fit the batch of {cap} trials this run "
                     "compiles: choose --chunk at most the batch (or a larger --batch)")
  plans, timings = [], {}
  for task in tasks:
    os.makedirs(task.chunk_dir, exist_ok=True)
    n_trials = len(task.rows)
    size = chunk_plan(task.chunk_dir, even_chunks(n_trials, chunk or cap, n_dev))
    if size > cap:
      raise ValueError(f"{task.name} was started with chunks of {size} trials, more than the "
                       f"batch of {cap} this run compiles; resume it with --batch {size} or more")
    paths = chunk_paths(task.chunk_dir, n_trials, size)
    mine = [k for k in range(len(paths)) if k % n_processes == process]
    todo = [k for k in mine if not usable(paths[k], bar)]
    if n_processes == 1:
      bar.skip(sum(min(size, n_trials - k * size) for k in mine if k not in todo))
    else:
      bar.total += sum(min(size, n_trials - k * size) for k in todo)
    plans.append((task, size, paths, todo))
    timings[task.name] = {"chunk": size, "compile_s": 0.0, "run_s": 0.0}
  packed, started = batches(plans, cap), set()
  if packed:
    commit = git_commit()
    mjx_model = jax.device_put(compiled_segments(setup, params, physics, int(steps))[0],
                               replicate)
  for batch in packed:
    total = sum(size for _, size, _, _ in batch)
    key = (setup.scene(), params, physics, int(steps), cap, segment, tuple(devices))
    compiled = _EXECUTABLES.get(key)
    if not deadline.allows(needs_compile=compiled is None):
      return timings
    rows = [task.rows.iloc[k * size:(k + 1) * size] for task, size, _, k in batch]
    real = sum(len(r) for r in rows)  # the trials of the batch, less the padding of short chunks
    padded = pd.concat([r if len(r) == size else pd.concat([r, r.iloc[[-1] * (size - len(r))]])
                        for r, (_, size, _, _) in zip(rows, batch)])
    models = [m for (task, size, _, _), r in zip(batch, rows)
              for m in _models(task, r, size)]
    if total < cap:  # the batch's own padding: repeats of its last trial, never read back
      padded = pd.concat([padded, padded.iloc[[-1] * (cap - total)]])
      models += models[-1:] * (cap - total)
    seeds, p_ec, p_ce = validate_batch(setup, params, padded["seed"].to_numpy(),
                                       padded["p_expl_chain"].to_numpy(),
                                       padded["p_chain_expl"].to_numpy(), steps)
    rates = padded["failure_rate"].fillna(0.0).to_numpy() if "failure_rate" in padded else 0.0
    args = [jax.device_put(x, shard) for x in
            (seeds, knobs(list(padded["strategy"]), models, p_ec, p_ce, rates))]
    first = [task.name for task, *_ in batch if task.name not in started]
    started.update(first)
    compile_s = 0.0
    if compiled is None:
      t0 = time.perf_counter()
      compiled = _EXECUTABLES[key] = Segmented(setup, params, physics, int(steps), segment,
                                               mjx_model, *args, shard=shard)
      compile_s = deadline.last_compile = time.perf_counter() - t0
      bar.compiled(compile_s)
      bar.note(f"compiled {' + '.join(task.name for task, *_ in batch)} in {compile_s:.1f} s "
               f"(batches of {cap} trials)")
    else:
      if batch is packed[0]:
        bar.compiled(None)
      if first:
        bar.note(f"{' + '.join(first)} run(s) the program compiled for its scene already")
    names = " + ".join(dict.fromkeys(task.name for task, *_ in batch))

    def after_segment(done: int, seconds: float) -> bool:
      bar.inside(names, done, int(steps), real)
      return deadline.allows_segment(seconds)

    t0 = time.perf_counter()
    outcome = compiled(mjx_model, *args, after_segment)
    if outcome is None:
      bar.note(f"stopped inside a batch before the time limit: its {total} trials are run again "
               "by the next run")
      return timings
    outcome = jax.tree_util.tree_map(np.asarray, outcome)
    seconds = deadline.last_run = time.perf_counter() - t0
    start = 0
    for (task, size, path, k), part in zip(batch, rows):
      share = size / total
      mine = jax.tree_util.tree_map(lambda x: x[start:start + len(part)], outcome)
      start += size
      timing = timings[task.name]
      timing["compile_s"] += compile_s * share
      timing["run_s"] += seconds * share
      write_parquet(task.frame(part, mine), path, {
          **task.meta, "chunk": k, "batch": cap, "compile_s": compile_s * share,
          "run_s": seconds * share,
          "devices": [f"{n_dev} x {devices[0].device_kind}"], "commits": [commit]})
      bar.update(task.name, len(part), seconds * share)
  return timings


def _models(task: Task, rows: pd.DataFrame, size: int) -> list:
  """The model reading of each of a chunk's ``size`` trials (its rows, then the padding)."""
  names = list(rows["variant"]) + [rows["variant"].iloc[-1]] * (size - len(rows))
  return [task.models[name] for name in names]


def chunks_done(task: Task) -> Optional[list]:
  """The paths of all of a task's chunks once every one exists whole, else None."""
  size = planned_size(task.chunk_dir)
  if size is None:
    return None
  paths = chunk_paths(task.chunk_dir, len(task.rows), size)
  return paths if all(os.path.exists(p) and readable(p) for p in paths) else None


def read_chunks(paths) -> tuple:
  """(the chunks' rows as one frame, their metadata) of a task's finished chunks."""
  return (pd.concat([pd.read_parquet(p) for p in paths], ignore_index=True),
          [read_metadata(p) for p in paths])


def remove_chunks(chunk_dir: str) -> None:
  """Removes a task's chunk folder, and its parent once no other task is in progress there."""
  if not os.path.isdir(chunk_dir):
    return
  shutil.rmtree(chunk_dir, ignore_errors=True)
  try:
    os.rmdir(os.path.dirname(chunk_dir))
  except OSError:
    pass  # other tasks still in progress
