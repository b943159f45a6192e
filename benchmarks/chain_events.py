"""Where do aligning's chains go (C2-C4)? Traced trials of several strategies at one cell, the
same seeds, every join classified by what it joined and how it ended, and every head's end by
the condition that ended it.

    python benchmarks/chain_events.py [SEEDS] [P_EXPL_CHAIN] [P_CHAIN_EXPL] [--model k=v]
        [--param k=v] [--physics k=v] [--strategies ...]
    # default 8 seeds at C3's corner (1.0, 0.001), 5 robots, 1,000 s, static and aligning

A join is *to the nest* (a new chain), *to a tail* (a lit member with no lit member joined to
it) or *a branch* (to a lit member that already has a lit member joined to it); each ends
positioned (REACHED), given up (GIVE_UP) or neither by the horizon. A head is a lit member whose
join was to the nest; its end is the row that unchains it (MERGE, LEAVE, ALONE), and where the
robot that ended it is next positioned (a new head, a tail, a branch or none by the horizon)
and whether its first try after that was a join to the nest that gave up (a count that never
occurred is not printed).
Prints the counts a trial, per strategy, and the chains at the end with their SE; then, per
strategy, the heads (lit blue members that perceive the nest: what ``n_chains`` counts at the
end) averaged over each tenth of the run, the share of an explorer's orbit round the nest
(radius 0.31 m) from which no lit member is within the camera's range (occlusion ignored), and
for the heads that merged how long the two heads had coexisted and how far apart they began,
and how far a head turned round the nest in the 60 s after a follower was positioned behind it.
With ``--plot PNG``, a figure of each head's angle round the nest over the run (the first
``--plot-seeds`` seeds of every strategy), with the steps where a head merged or left.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import swarmjax as sj  # noqa: E402
from swarmjax.batch import run_batch  # noqa: E402
from swarmjax.cli import parse_overrides, physics_overrides  # noqa: E402
from swarmjax import controller  # noqa: E402
from swarmjax.codes import Colour  # noqa: E402
from swarmjax.controller import TABLE_ROWS, Cond  # noqa: E402

ROW = {row[1]: i for i, row in reversed(list(enumerate(TABLE_ROWS)))}  # first row per condition


def classify(trace, lit, trial: int, n: int):
  """Counts of one traced trial: joins by target and ending, heads' ends by row. ``lit``:
  (trials, T, n) lit members over the trace."""
  rows = trace.row[trial]  # (T, n)
  anchor = trace.ctrl.anchor[trial]
  lit = lit[trial]
  counts = {}
  add = lambda k: counts.__setitem__(k, counts.get(k, 0) + 1)  # noqa: E731
  steps = rows.shape[0]
  joins = {}  # robot -> [(step, kind, end)] in time order
  for t, i in zip(*np.nonzero(rows == ROW[Cond.JOIN])):
    if t + 1 >= steps:
      continue
    a = anchor[t + 1, i]
    if a == n:
      kind = "nest"
    elif (lit[t] & (anchor[t] == a)).any():
      kind = "branch"
    else:
      kind = "tail"
    later = rows[t + 1:, i]
    ends = np.nonzero((later == ROW[Cond.REACHED]) | (later == ROW[Cond.GIVE_UP]))[0]
    end = "open" if not len(ends) else (
        "reached" if later[ends[0]] == ROW[Cond.REACHED] else "gave_up")
    add(f"join_{kind}")
    add(f"join_{kind}_{end}")
    joins.setdefault(i, []).append((t, kind, end))
  for cond in (Cond.MERGE, Cond.LEAVE, Cond.ALONE):
    for t, i in zip(*np.nonzero(rows == ROW[cond])):
      who = "head" if anchor[t, i] == n else "member"
      add(f"{who}_end_{cond.name.lower()}")
      if who == "head" and cond != Cond.ALONE:
        # where the robot that ended a head is next positioned: a new head, or another chain
        after = [(kind, end) for s, kind, end in joins.get(i, []) if s > t]
        nxt = [kind for kind, end in after if end == "reached"][:1]
        add(f"head_{cond.name.lower()}_then_{nxt[0] if nxt else 'none'}")
        if after and after[0] == ("nest", "gave_up"):  # its first try to start over failed
          add(f"head_{cond.name.lower()}_restart_gave_up")
  return counts


def head_track(trace, lit, trial: int, n: int):
  """(head (T, n): lit blue members joined to the nest, bearing (T, n): each robot's angle round
  the nest at the origin) of one traced trial."""
  head = lit[trial] & (trace.ctrl.anchor[trial] == n) & (trace.ctrl.colour[trial] == Colour.BLUE)
  pose = trace.pose[trial]
  return head, np.arctan2(pose[..., 1], pose[..., 0])


def degrees_turned(a, b):
  """From bearing ``b`` to bearing ``a`` (radians), in degrees within (-180, 180],
  counter-clockwise positive."""
  return np.degrees(np.angle(np.exp(1j * (a - b))))


def degrees_apart(a, b):
  """The angle between two bearings (radians), in degrees within [0, 180]."""
  return abs(degrees_turned(a, b))


def head_merges(trace, trial: int, head, bearing, t_control: float):
  """[(seconds both heads had been heads, degrees apart round the nest then)] for each head
  that ended by merging in one traced trial; its partner is the closest other head."""
  rows, pose = trace.row[trial], trace.pose[trial]
  found = []
  for t, i in zip(*np.nonzero(rows == ROW[Cond.MERGE])):
    others = [j for j in np.nonzero(head[t])[0] if j != i]
    if not head[t, i] or not others:
      continue
    j = min(others, key=lambda j: np.linalg.norm(pose[t, i, :2] - pose[t, j, :2]))
    both = head[: t + 1, i] & head[: t + 1, j]
    start = t - int(np.argmin(both[::-1])) + 1 if not both.all() else 0
    found.append(((t - start) * t_control, degrees_apart(bearing[start, i], bearing[start, j])))
  return found


def head_shifts(trace, trial: int, head, bearing, n: int, window: int):
  """Degrees a head turned round the nest (counter-clockwise positive) over ``window`` steps
  from each join that positioned a follower behind it, in one traced trial."""
  rows, anchor = trace.row[trial], trace.ctrl.anchor[trial]
  steps = rows.shape[0]
  shifts = []
  for t, i in zip(*np.nonzero(rows == ROW[Cond.REACHED])):
    h = anchor[t, i]
    if h >= n or not head[t, h] or t + window >= steps or not head[t:t + window + 1, h].all():
      continue
    shifts.append(degrees_turned(bearing[t + window, h], bearing[t, h]))
  return shifts


def plot_heads(trace, lit, strategy, seed, chains, n: int, params: sj.Params, path: str,
               title: str, per_strategy: int):
  """Saves (PNG) each head's angle round the nest over time: one panel per strategy (rows) and
  seed (columns), one colour per robot, its merges (x) and leaves (o) marked; ``chains``
  (trials,) the chains at the end."""
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt

  names = list(dict.fromkeys(strategy))
  fig, axes = plt.subplots(len(names), per_strategy, figsize=(3.2 * per_strategy, 2.4 * len(names)),
                           sharex=True, sharey=True, squeeze=False, constrained_layout=True)
  every = int(round(1 / params.t_control))  # one point a second
  for r, s in enumerate(names):
    for c, k in enumerate(np.nonzero(strategy == s)[0][:per_strategy]):
      ax = axes[r, c]
      head, bearing = head_track(trace, lit, k, n)
      t = np.arange(head.shape[0]) * params.t_control
      degrees = np.degrees(bearing)
      for i in range(n):
        at = np.nonzero(head[:, i])[0][::every]
        ax.plot(t[at], degrees[at, i], ".", ms=1.5, color=f"C{i}")
      for cond, mark in ((Cond.MERGE, "x"), (Cond.LEAVE, "o")):
        at, i = np.nonzero((trace.row[k] == ROW[cond]) & head)
        ax.plot(t[at], degrees[at, i], mark, ms=5, mfc="none", color="black",
                label=cond.name.lower() if r == c == 0 else None)
      ax.set_title(f"{s}, seed {seed[k]}: {int(chains[k])} chains at the end", fontsize=8)
      ax.set_ylim(-180, 180)
      ax.set_yticks([-180, -90, 0, 90, 180])
  for ax in axes[-1]:
    ax.set_xlabel("time (s)")
  for ax in axes[:, 0]:
    ax.set_ylabel("head's angle round the nest")
  axes[0, 0].legend(loc="lower left", fontsize=7, frameon=False)
  fig.suptitle(title, fontsize=9)
  fig.savefig(path, dpi=110)
  plt.close(fig)


def course(trace, lit, trials, steps: int, params: sj.Params):
  """(heads per tenth of the run (10,), free share of the orbit) over ``trials``, sampled every
  50 steps."""
  sample = np.arange(0, steps, 50)
  lit = lit[trials][:, sample]
  nest = lit.shape[-1]  # scene index of the nest: n (perception.Scene)
  heads = (lit & (trace.ctrl.colour[trials][:, sample] == Colour.BLUE)
           & trace.seen[trials][:, sample][..., nest]).sum(-1).mean(0)
  angle = np.linspace(0, 2 * np.pi, 360, endpoint=False)
  orbit = 0.31 * np.stack([np.cos(angle), np.sin(angle)], 1)  # (360, 2)
  xy = trace.pose[trials][:, sample, :, :2]  # (trials, samples, n, 2)
  gap = np.linalg.norm(orbit[:, None, None, None] - xy[None], axis=-1)  # (360, trials, samples, n)
  reach = params.d_camera + params.r_sbot
  free = (~((gap <= reach) & lit[None])).all(-1).mean()
  return heads[: len(sample) // 10 * 10].reshape(10, -1).mean(1), free


def main() -> None:
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("seeds", type=int, nargs="?", default=8)
  ap.add_argument("p_expl_chain", type=float, nargs="?", default=1.0)
  ap.add_argument("p_chain_expl", type=float, nargs="?", default=0.001)
  ap.add_argument("--strategies", nargs="+", default=["static", "aligning"])
  ap.add_argument("--robots", type=int, default=5)
  ap.add_argument("--seconds", type=float, default=1000.0)
  ap.add_argument("--model", action="append", default=[], metavar="NAME=VALUE",
                  help="a Model reading for every trial, e.g. head_align=never")
  ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                  help="a Params field for every trial, e.g. camera_distance_noise=0")
  ap.add_argument("--physics", action="append", default=[], metavar="NAME=VALUE",
                  help="a Physics setting for every trial, e.g. solver_iterations=2")
  ap.add_argument("--plot", metavar="PNG", help="draw the heads' angles round the nest here")
  ap.add_argument("--plot-seeds", type=int, default=3, help="seeds per strategy in --plot")
  args = ap.parse_args()
  model = sj.Model(**parse_overrides(args.model, sj.Model, "model"))
  params = sj.Params(**parse_overrides(args.param, sj.Params, "param"))
  physics = physics_overrides(args.physics, params)
  strategy = np.repeat(args.strategies, args.seeds)
  seed = np.tile(np.arange(args.seeds), len(args.strategies))
  setup = sj.Setup(args.robots, args.strategies[0], None)
  steps = int(round(args.seconds / params.t_control))
  out, trace = run_batch(setup, seed, args.p_expl_chain, args.p_chain_expl, steps, params=params,
                         physics=physics, strategies=list(strategy), model=model, record=True)
  lit = np.asarray(controller.lit(trace.ctrl))  # (trials, T, n)
  rows = []
  for k, (s, sd) in enumerate(zip(strategy, seed)):
    rows.append(dict(strategy=s, seed=sd, chains=int(out.n_chains[k]),
                     **classify(trace, lit, k, args.robots)))
  f = pd.DataFrame(rows).fillna(0)
  by = f.groupby("strategy", sort=False)
  res = by.mean(numeric_only=True).drop(columns="seed").round(2)
  res["chains_se"] = by["chains"].sem().round(2)
  pd.set_option("display.width", 250)
  print(f"P e->c {args.p_expl_chain}, P c->e {args.p_chain_expl}, {args.seeds} seeds, "
        f"{args.robots} robots, {args.seconds:.0f} s, model {model}, params {args.param}, "
        f"physics {args.physics}")
  print(res.T.sort_index().to_string())
  for s in args.strategies:
    trials = np.nonzero(strategy == s)[0]
    heads, free = course(trace, lit, trials, steps, params)
    print(f"{s}: heads per tenth of the run {np.round(heads, 2).tolist()}; "
          f"orbit out of sight of every lit member {free:.3f}")
    merges, shifts = [], []
    for k in trials:
      head, bearing = head_track(trace, lit, k, args.robots)
      merges += head_merges(trace, k, head, bearing, params.t_control)
      shifts += head_shifts(trace, k, head, bearing, args.robots,
                            int(round(60 / params.t_control)))
    merges = np.array(merges)
    if shifts:
      shifts = np.array(shifts)
      print(f"{s}: {len(shifts)} followers positioned behind a head; the head turned "
            f"{np.percentile(abs(shifts), [25, 50, 75, 90]).round(1).tolist()} degrees round the "
            "nest in the next 60 s (quartiles, 90th percentile); of the turns over 5 degrees "
            f"{(shifts > 5).sum()} counter-clockwise, {(shifts < -5).sum()} clockwise")
    if len(merges):
      q = lambda a: np.percentile(a, [25, 50, 75]).round(1).tolist()  # noqa: E731
      print(f"{s}: {len(merges)} head merges; both heads for {q(merges[:, 0])} s (quartiles), "
            f"then {q(merges[:, 1])} degrees apart round the nest")
  if args.plot:
    readings = ", ".join(args.model + args.param + args.physics) or "the defaults"
    plot_heads(trace, lit, strategy, seed, np.asarray(out.n_chains), args.robots, params,
               args.plot, f"Heads round the nest: P e->c {args.p_expl_chain}, P c->e "
               f"{args.p_chain_expl}, {args.robots} robots, {readings}",
               min(args.plot_seeds, args.seeds))
    print(f"figure: {args.plot}")


if __name__ == "__main__":
  main()
