"""The bodies of the commands that read or draw finished runs: check, compare, replay and
snapshot, and the guard that keeps commands off committed files."""

import os

from swarmjax.checks import count
from swarmjax.runs.storage import require_writable_folder, tracked_files


def refuse_committed(paths, overwrite: bool) -> None:
  """Refuses to write over files or folders committed to git unless --overwrite names them."""
  for path in paths:
    if overwrite or not os.path.exists(path):
      continue
    folder, name = ((path, None) if os.path.isdir(path)
                    else os.path.split(os.path.abspath(path)))
    tracked = tracked_files(folder)
    if (name in tracked) if name else tracked:
      raise ValueError(f"{path!r} is committed to git: add --overwrite to replace it")


def check(out_dir: str, partial: bool = False) -> int:
  """Prints what ``swarmjax.analysis.check.check_sweep`` found; 0 when sound, 1 otherwise."""
  from swarmjax.analysis.check import check_sweep
  if not os.path.isdir(out_dir):
    raise ValueError(f"{out_dir!r} is not a folder")
  found = check_sweep(out_dir, partial)
  for problem in found.problems:
    print(f"problem: {problem}")
  verdict = "ok" if found.ok else count(len(found.problems), "problem")
  print(f"{verdict}: {found.n_trials:,} trials in {found.n_setups} setup tables, "
        f"{found.n_nan} with NaN ({out_dir})")
  if partial:
    print(f"{count(found.n_missing, 'setup table')} not run yet")
  if found.n_setups:
    print(f"ran on {', '.join(sorted(found.devices))}; commits {', '.join(sorted(found.commits))}; "
          f"compile {found.compile_s:.0f} s + run {found.run_s:.0f} s "
          f"({found.n_trials / max(found.run_s, 1e-9):.1f} trials/s while running)")
  return 0 if found.ok else 1


def compare(args) -> None:
  """Prints (and with --out writes) summary.compare_grids of two sweep folders."""
  from swarmjax.analysis.summary import compare_grids
  from swarmjax.runs.storage import read_trials
  for folder in (args.a, args.b):
    if not os.path.isdir(folder):
      raise ValueError(f"{folder!r} is not a folder")
  if args.sigmas <= 0:
    raise ValueError(f"--sigmas must be > 0, got {args.sigmas}")
  table = compare_grids(read_trials(args.a), read_trials(args.b), args.sigmas)
  if table.empty:
    raise ValueError(f"{args.a!r} and {args.b!r} share no setup")
  if args.out:
    table.to_csv(args.out, index=False)
  differ = config_differences(args.a, args.b)
  if differ:
    print(f"the two folders ran different configs, which differ in: {'; '.join(differ)}\n")
  print(f"B = {args.b} against A = {args.a}; difference B - A of the grid means (SE); "
        f"'within': share of pairs whose cells differ by at most {args.sigmas:g} SE\n")
  print("| setup | measure | A | B | difference | within |")
  print("|---|---|---|---|---|---|")
  for r in table.itertuples():
    print(f"| {r.setup_id} | {r.label} | {r.mean_a:.4g} | {r.mean_b:.4g} | "
          f"{r.difference:+.3g} ({r.se:.2g}) | {r.within:.0%} of {r.pairs} |")


def config_differences(a: str, b: str) -> list:
  """'field: A -> B' for each config field (of params, physics and model: each of their fields)
  where two sweep folders' recorded configs differ."""
  from swarmjax.runs.storage import stored_config
  ca, cb = stored_config(a) or {}, stored_config(b) or {}
  out = []
  for key in sorted(set(ca) | set(cb)):
    va, vb = ca.get(key), cb.get(key)
    if isinstance(va, dict) and isinstance(vb, dict):
      out += [f"{key}.{k}: {va.get(k)} -> {vb.get(k)}" for k in sorted(set(va) | set(vb))
              if va.get(k) != vb.get(k)]
    elif va != vb:
      shown = [v if not isinstance(v, list) or len(v) <= 6 else f"{len(v)} values"
               for v in (va, vb)]
      out.append(f"{key}: {shown[0]} -> {shown[1]}")
  return out


def calibrate(args):
  from swarmjax.calibration.command import calibrate as run
  return run(args)


def replay(args) -> int:
  """Prints the recorded and the replayed measures of one trial; 0 when the rows are the same
  to the bit, 1 otherwise."""
  from swarmjax.runs import replay as rp
  if len(args.cell) != 2:
    raise ValueError(f"--cell takes two probabilities, P_EXPL_CHAIN,P_CHAIN_EXPL; got {args.cell}")
  if args.snapshot:
    if not args.snapshot.lower().endswith(".png"):
      raise ValueError(f"--snapshot {args.snapshot!r}: the picture is a PNG file, name it *.png")
    require_writable_folder(os.path.dirname(os.path.abspath(args.snapshot)), "--snapshot's folder")
  row, again, trace, size = rp.replay(args.dir, args.setup, *args.cell, args.seed,
                                      record=bool(args.snapshot))
  differ = rp.differences(row, again)
  for column in ("success", "completion_time_s", "n_chains", "max_distance_m"):
    print(f"{column}: recorded {row[column]}, replayed {again[column]}")
  print(f"replayed alone in a batch of {size} trials: "
        + ("the same to the bit" if not differ else
           f"{len(differ)} columns differ ({', '.join(c for c, *_ in differ)})"))
  if args.snapshot:
    from swarmjax.analysis import plot
    config, spec = rp.recorded_trial(args.dir, args.setup, *args.cell, args.seed)[:2]
    import numpy as np
    steps = np.linspace(0, config.steps - 1, 5).round().astype(int)
    title = f"{args.setup}, P e->c {args.cell[0]:g}, P c->e {args.cell[1]:g}, seed {args.seed}"
    plot.snapshots(trace, spec.setup(), config.params, steps, args.snapshot, title,
                   seed=args.seed)
    plot.timeline(trace, config.params, args.snapshot[:-len(".png")] + "-timeline.png", title)
    print(f"drawn to {args.snapshot} (the trace of a batch of one)")
  return 0 if not differ else 1


def snapshot(args):
  import jax
  import numpy as np

  import swarmjax as sj
  from swarmjax.analysis import plot
  if args.prey_distance is not None and not args.prey_distance > 0:
    raise ValueError(f"--prey-distance {args.prey_distance:g} cm: the prey must lie outside the "
                     "nest (nest edge to prey edge > 0 cm)")
  from swarmjax.cli.values import parse_overrides
  prey = None if args.prey_distance is None else args.prey_distance / 100
  setup = sj.Setup(args.robots, args.strategy, prey, args.obstacles, args.dynamic_prey)
  params = sj.Params(**parse_overrides(args.param, sj.Params, "param"))
  if args.panels < 1:
    raise ValueError("--panels must be >= 1")
  if not args.out.lower().endswith(".png"):
    raise ValueError(f"--out {args.out!r}: the picture is a PNG file, name it *.png")
  require_writable_folder(os.path.dirname(os.path.abspath(args.out)), "--out's folder")
  refuse_committed([args.out, args.out[:-len(".png")] + "-timeline.png"], args.overwrite)
  outcome, trace = sj.run_batch(setup, [args.seed], args.p_expl_chain, args.p_chain_expl,
                                args.steps, params=params, record=True)
  one = jax.tree_util.tree_map(lambda x: x[0], trace)
  steps = np.linspace(0, args.steps - 1, args.panels).round().astype(int)
  os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
  title = (f"{args.strategy}, {args.robots} robots, seed {args.seed}, P expl->chain "
           f"{args.p_expl_chain}, P chain->expl {args.p_chain_expl}")
  plot.snapshots(one, setup, params, steps, args.out, title, seed=args.seed)
  timeline = args.out[:-len(".png")] + "-timeline.png"
  plot.timeline(one, params, timeline, title)
  print(f"{args.out} and {timeline}: chains {int(outcome.n_chains[0])}, "
        f"longest {int(outcome.chain_length[0])} "
        f"members, max distance {float(outcome.max_distance[0]):.2f} m")
