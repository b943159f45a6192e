"""The scripted behaviour claims: B1 (an explorer circling the nest) and B2 (a lone moving
chain of three turning round it)."""

import math

import numpy as np

from swarmjax.sim.params import Params
from swarmjax.sim.physics import Physics
from swarmjax.sim.setup import Setup


def scenes(params: Params, physics: Physics = Physics(), seeds: int = 8) -> dict:
  """The scripted behaviour claims at ``params``: B1 (explorer_circle, ``seeds`` seeds) and B2
  (chain_turns, 2 seeds)."""
  return {"B1": explorer_circle(params, physics, seeds=range(seeds)),
          "B2": chain_turns(params, physics)}


def recorded_scenes(out_dir: str, variants, seeds: int = 8) -> dict:
  """scenes() of the named variants at the Params and Physics a folder recorded."""
  from swarmjax.calibration.runner import recorded_config
  config = recorded_config(out_dir)
  by_params = {}
  for v in config.variants:
    if v.name in variants:
      by_params.setdefault(v.apply(config.params), []).append(v.name)
  out = {}
  for params, names in by_params.items():
    measured = scenes(params, config.physics, seeds)
    out.update({name: measured for name in names})
  return out


def explorer_circle(params: Params = Params(), physics: Physics = Physics(), seeds=range(8),
                    seconds: float = 60.0, settle: float = 10.0):
  """Seconds per full circle of one forward explorer around the nest (thesis: 10-15 s), from
  a scripted start at d_expl from the nest's edge, heading along the circle, default noise;
  P expl->chain is 1e-9, so that it never joins the nest (a misread nest colour may still make
  it lost for a step, as in any trial).

  Returns (mean seconds, SE over seeds, mean orbit radius from the nest centre in m).
  """
  from swarmjax.sim.batch import run_scenario
  from swarmjax.sim.controller import initial_controller
  r = params.r_nest + params.d_expl
  pose = np.array([[r, 0.0, -math.pi / 2]])
  steps = int(round(seconds / params.t_control))
  skip = int(round(settle / params.t_control))
  periods, radii = [], []
  for seed in seeds:
    _, trace = run_scenario(Setup(1, "moving"), pose, initial_controller(1), steps,
                            seed=int(seed), p_expl_chain=1e-9, params=params, physics=physics)
    xy = trace.pose[skip:, 0, :2]
    angle = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
    rate = abs(angle[-1] - angle[0]) / ((len(angle) - 1) * params.t_control)
    periods.append(2 * math.pi / rate)
    radii.append(float(np.linalg.norm(xy, axis=1).mean()))
  periods = np.array(periods)
  return float(periods.mean()), float(periods.std(ddof=1) / math.sqrt(len(periods))), \
      float(np.mean(radii))


def straight_chain(n: int, params: Params = Params()):
  """(pose (n, 3), Controller): n lit members along +x from the nest, each 2 cm beyond d_chain
  of the one before, headings along +y, colours blue-green-red..., the last one CHAIN_LAST."""
  from swarmjax.sim.codes import CHAIN_COLOURS, State
  from swarmjax.sim.controller import Controller
  gap = params.d_chain + 0.02
  x = params.r_nest + gap + np.arange(n) * (params.r_sbot + gap)
  pose = np.stack([x, np.zeros(n), np.full(n, np.pi / 2)], -1)
  state = np.full(n, State.CHAIN_NOT_LAST, np.int32)
  state[-1] = State.CHAIN_LAST
  ctrl = Controller(state=state, colour=np.array([CHAIN_COLOURS[k % 3] for k in range(n)],
                                                 np.int32),
                    positioned=np.ones(n, bool), saved=np.zeros(n, np.int32),
                    anchor=np.array([n, *range(n - 1)], np.int32),
                    join_step=np.arange(n, dtype=np.int32), failed=np.zeros(n, bool))
  return pose, ctrl


def chain_turns(params: Params = Params(), physics: Physics = Physics(), seeds=range(2),
                seconds: float = 300.0):
  """Circles a lone moving chain of three (no explorers, no joins, no probabilistic leaves)
  makes round the nest in ``seconds`` (thesis, B2: a whole one in five minutes), measured at its
  tail. Returns (mean circles, SE over seeds, members still connected at the end, mean)."""
  from swarmjax.sim.batch import run_scenario
  pose, ctrl = straight_chain(3, params)
  steps = int(round(seconds / params.t_control))
  turns, connected = [], []
  for seed in seeds:
    outcome, trace = run_scenario(Setup(3, "moving"), pose, ctrl, steps, seed=int(seed),
                                  p_expl_chain=1e-9, p_chain_expl=1e-9, params=params,
                                  physics=physics)
    angle = np.unwrap(np.arctan2(trace.pose[:, -1, 1], trace.pose[:, -1, 0]))
    turns.append(abs(angle[-1] - angle[0]) / (2 * math.pi))
    connected.append(int(outcome.n_connected))
  turns = np.array(turns)
  return float(turns.mean()), float(turns.std(ddof=1) / math.sqrt(len(turns))), \
      float(np.mean(connected))
