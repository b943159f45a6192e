"""What a run shows and when it stops: a progress line with an honest ETA (the compiles still to
come counted), and the deadline of ``--time-limit`` and Ctrl-C."""

import math
import sys
import time
from typing import Optional

import numpy as np


class Progress:
  """One line per update: trials done, trials/s and ETA over the whole run."""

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

  def inside(self, label: str, done_steps: int, steps: int, trials: int):
    """A batch in flight: ``done_steps`` of its ``steps`` run, for ``trials`` trials."""
    if not self.enabled:
      return
    share = trials * done_steps / steps
    rate = self.run_trials / self.run_seconds if self.run_seconds else float("nan")
    print(f"  ... {label}: step {done_steps:,}/{steps:,} of a batch of {trials:,} trials "
          f"({self.done + share:,.0f}/{self.total:,} trials"
          + (f", {rate:.1f} trials/s so far" if rate == rate else "") + ")",
          file=self.stream, flush=True)

  def note(self, text: str):
    if self.enabled:
      print(text, file=self.stream, flush=True)


def _clock(seconds: float) -> str:
  if not math.isfinite(seconds):
    return "--:--:--"
  seconds = int(round(seconds))
  return f"{seconds // 3600:d}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class Deadline:
  """Stops a run between batches once the next one would end past ``limit`` seconds after the
  start, judging by the last batch's run time and, before a program's first batch, its compile
  time as well (``None``: no limit)."""

  def __init__(self, limit: Optional[float]):
    self.limit, self.start = limit, time.monotonic()
    self.last_run, self.last_compile = 0.0, 0.0
    self.reached = False
    self.interrupted = False  # Ctrl-C: stop before the next batch

  def allows(self, needs_compile: bool) -> bool:
    if self.interrupted:
      return False
    if self.limit is None:
      return True
    expected = self.last_run + (self.last_compile if needs_compile else 0.0)
    self.reached = time.monotonic() - self.start + expected > self.limit
    return not self.reached

  def allows_segment(self, seconds: float) -> bool:
    """Whether another segment of ``seconds`` (the last one's time) ends inside the limit; a
    Ctrl-C lets the batch finish (its work is kept), the limit stops it (its work is lost)."""
    if self.limit is None:
      return True
    self.reached = time.monotonic() - self.start + seconds > self.limit
    return not self.reached
