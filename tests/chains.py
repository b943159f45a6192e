"""Chain geometry measured from a trial's trace, for the emergent-behaviour tests."""

import numpy as np

from swarmjax.sim.codes import State

CHAIN = (State.CHAIN_LAST, State.CHAIN_NOT_LAST)


def links(trace, t):
  """(n,) index of each lit member's previous robot (-2: the nest, -1: no valid link) at step t.

  A link is the member a robot joined (its anchor) if that one is still lit and joined earlier.
  """
  n = trace.ctrl.state.shape[-1]
  lit = np.isin(trace.ctrl.state[t], CHAIN) & trace.ctrl.positioned[t]
  anchor, joined = trace.ctrl.anchor[t], trace.ctrl.join_step[t]
  prev = np.full(n, -1)
  for i in np.flatnonzero(lit):
    a = anchor[i]
    if a == n:
      prev[i] = -2
    elif 0 <= a < n and lit[a] and joined[a] < joined[i]:
      prev[i] = a
  return prev


def bends(trace, t):
  """Turning angles (rad, 0 = straight) at interior members of anchored chains at step t."""
  prev = links(trace, t)
  xy = trace.pose[t, :, :2]
  out = []
  for i in range(len(prev)):
    if prev[i] == -1:
      continue
    back = (np.zeros(2) if prev[i] == -2 else xy[prev[i]]) - xy[i]
    for j in np.flatnonzero(prev == i):
      ahead = xy[j] - xy[i]
      cos = back @ ahead / (np.linalg.norm(back) * np.linalg.norm(ahead))
      out.append(np.pi - np.arccos(np.clip(cos, -1, 1)))
  return out


def tail_rotation(trace):
  """Net angle (rad, counter-clockwise positive) swept around the nest by lit tail members
  (CHAIN_LAST) of a trial, summed over the steps where a robot is a tail at both ends."""
  tail = (trace.ctrl.state == State.CHAIN_LAST) & trace.ctrl.positioned  # (T, n)
  angle = np.arctan2(trace.pose[..., 1], trace.pose[..., 0])
  turn = np.angle(np.exp(1j * (angle[1:] - angle[:-1])))
  return float((turn * (tail[1:] & tail[:-1])).sum())
