"""Command line: ``swarmjax sweep`` (the full grid, resumable), ``report``, ``check``,
``compare``, ``calibrate`` and ``snapshot``. Each command parses its options into records and
calls the library; what it does lives in the layer it belongs to."""

import argparse
import dataclasses
import os
import signal
import sys

from swarmjax import __version__ as VERSION
from swarmjax.cli.commands import calibrate, check, compare, refuse_committed, replay, snapshot
from swarmjax.cli.values import parse_list, parse_overrides, parse_seeds, physics_overrides
from swarmjax.runs.design import EXPERIMENTS, PRESETS, SEGMENT_STEPS
from swarmjax.sim.model import CHOICES, STRATEGIES, Model
from swarmjax.sim.params import GRID_PROBABILITIES, Params
from swarmjax.sim.physics import Physics

CALIBRATION_SETS = ("defaults", "compare", "sensitivity", "sensitivity-defaults")



def defaults_epilog() -> str:
  params = ", ".join(f"{f.name}={getattr(Params(), f.name)}"
                     for f in dataclasses.fields(Params))
  physics = ", ".join(f"{f.name}={getattr(Physics(), f.name)}"
                      for f in dataclasses.fields(Physics))
  model = "; ".join(f"{name}={getattr(Model(), name)} (one of {', '.join(choices)})"
                    for name, choices in CHOICES.items())
  smoke = ", ".join(f"{k}={v}" for k, v in PRESETS["smoke"].items())
  return (f"{EXIT_HELP}\n\n"
          f"model parameters (--param NAME=VALUE): {params}\n\n"
          f"model readings where the thesis is open (--model NAME=VALUE; docs/model.md): "
          f"{model}\n\n"
          f"physics settings (--physics NAME=VALUE): {physics}\n\n"
          f"--preset smoke: {smoke}")


def build_parser() -> argparse.ArgumentParser:
  parser = argparse.ArgumentParser(prog="swarmjax", description=__doc__)
  parser.add_argument("--version", action="version", version=f"swarmjax {VERSION}")
  sub = parser.add_subparsers(dest="command", required=True)
  from swarmjax.runs.design import SweepConfig
  full = SweepConfig()  # the full grid the help texts quote

  sweep = sub.add_parser(
      "sweep", help="run (or resume) the probability-grid sweep",
      formatter_class=argparse.RawDescriptionHelpFormatter, epilog=defaults_epilog(),
      description="Runs every selected setup over the probability grid and seed list. With no "
      "options: the thesis's full design, 24 setups x 10 x 10 pairs x 100 seeds, 10,000 steps.")
  sweep.add_argument("--experiment", type=parse_list(str, "--experiment"),
                     help="experiments, comma-separated, of "
                     f"{', '.join(EXPERIMENTS)} (default: {','.join(full.experiments)}, the "
                     "thesis's)")
  sweep.add_argument("--strategy", type=parse_list(str, "--strategy"),
                     help=f"strategies (default: {','.join(full.strategies)})")
  sweep.add_argument("--robots", type=parse_list(int, "--robots"),
                     help="chain-formation group sizes (default: "
                     f"{','.join(map(str, full.robots))}; goal search uses {full.goal_robots})")
  sweep.add_argument("--group-sizes", type=parse_list(int, "--group-sizes"),
                     help="the group_size experiment's robot counts (default: "
                     f"{','.join(map(str, full.group_sizes))}): chain formation and goal search "
                     "at each, the start disc scaled past 10 robots (Params.r_init_rule)")
  sweep.add_argument("--failure-rates", type=parse_list(float, "--failure-rates"),
                     help="the robot_failures experiment's rates, failures per robot and second "
                     f"(default: {','.join(f'{r:g}' for r in full.failure_rates)}): chain "
                     f"formation and goal search of {full.goal_robots} robots at each; a failed "
                     "robot stands still with its LEDs off for the rest of the trial")
  sweep.add_argument("--obstacle-counts", type=parse_list(int, "--obstacle-counts"),
                     help="the obstacles experiment's counts (default: "
                     f"{','.join(map(str, full.obstacle_counts))}): goal search of "
                     f"{full.goal_robots} robots among that many static obstacles, drawn per seed "
                     "between the start disc and Params.obstacle_field (--param r_obstacle=, "
                     "obstacle_field=, obstacle_gap=; walls: --param arena=square|circle, "
                     "arena_size=)")
  sweep.add_argument("--prey-distance", type=parse_list(float, "--prey-distance"),
                     help="goal-search prey distances, cm from the nest's edge to the prey's "
                     f"edge (default: {','.join(map(str, full.prey_distances_cm))}: the thesis's "
                     "labels, which stand for its formula values n*d_chain + (n-1)*r_sbot + "
                     "d_camera, n = 3..8; any other value is taken literally)")
  sweep.add_argument("--seeds", type=parse_seeds,
                     help=f"seed list, e.g. 0-99 or 0,5,7-9 (default: 0-{len(full.seeds) - 1})")
  sweep.add_argument("--steps", type=int,
                     help=f"control steps per trial, 0.1 s each (default: {full.steps})")
  sweep.add_argument("--grid", type=parse_list(float, "--grid"),
                     help="probabilities for both axes (default: "
                     f"{','.join(map(str, full.grid))})")
  sweep.add_argument("--preset", help=f"start from a named subset: {', '.join(PRESETS)} "
                     "(default: none, the full grid)")
  sweep.add_argument("--out", default=os.path.join(SCRATCH, "sweep"),
                     help="output folder (default: %(default)s, a folder git ignores: the "
                     "committed results are changed only where --out names them)")
  sweep.add_argument("--chunk", type=int, help="trials per chunk, the unit a sweep writes and "
                     "resumes (default: the batch, split evenly)")
  sweep.add_argument("--batch", type=int, help="trials per compiled batch, padded to it, which "
                     "holds whole chunks of the setups of one scene; a trial's numbers depend on "
                     "the device and this size alone (default: 16 on a CPU, what fits half the "
                     "GPU's memory up to 32,768 on a GPU, times the device count; a scene with "
                     "fewer trials takes the smallest power of two that holds them)")
  sweep.add_argument("--overwrite", action="store_true",
                     help="replace a folder that holds a sweep with another config")
  sweep.add_argument("--param", action="append", metavar="NAME=VALUE",
                     help="override a model parameter (repeatable; list below)")
  sweep.add_argument("--physics", action="append", metavar="NAME=VALUE",
                     help="override a physics setting (repeatable; list below; substeps=S "
                     "alone sets the timestep to t_control / S)")
  sweep.add_argument("--model", action="append", metavar="NAME=VALUE",
                     help="choose a model reading (repeatable; list below)")
  sweep.add_argument("--segment", type=int, default=SEGMENT_STEPS,
                     help="control steps a batch runs between two looks at the clock: its "
                     "progress is shown and --time-limit honoured at each (default: %(default)s)")
  sweep.add_argument("--time-limit", type=float, metavar="SECONDS",
                     help="stop cleanly between chunks before the next one would end past this "
                          "many seconds (for wall-time-limited jobs; rerun to carry on)")
  sweep.add_argument("--shard", metavar="I/K",
                     help="run share I of K of the design into its own --out: every setup and "
                     "cell, the seeds at positions I, I+K, I+2K, ... of the seed list (for job "
                     "arrays or machines without a shared filesystem); `swarmjax merge` joins "
                     "the K folders")
  sweep.add_argument("--no-report", action="store_true", help="skip the figures at the end")
  sweep.add_argument("--coordinator", metavar="HOST:PORT",
                     help="jax.distributed coordinator, to share the sweep among several "
                     "processes (hosts) writing to one --out (default: a single process)")
  sweep.add_argument("--num-processes", type=int, default=1,
                     help="processes taking part, with --coordinator (default: %(default)s)")
  sweep.add_argument("--process-id", type=int, default=0,
                     help="this process's index, with --coordinator (default: %(default)s)")
  sweep.add_argument("--quiet", action="store_true", help="no progress output")

  merge = sub.add_parser("merge", help="join the folders of a design's --shard runs into one "
                         "sweep folder, as if it had run unsharded")
  merge.add_argument("out", help="new folder for the whole design")
  merge.add_argument("shards", nargs="+", help="the K shard folders (any order)")
  merge.add_argument("--no-report", action="store_true", help="skip the figures")

  report = sub.add_parser("report", help="figures and report.md from a sweep folder's tables")
  report.add_argument("dir", help="sweep output folder")
  report.add_argument("--overwrite", action="store_true",
                      help="rewrite the figures and report of a folder committed to git")

  check = sub.add_parser("check", help="verify a finished sweep folder: every trial of its "
                         "recorded config exactly once, values in range, summary.csv consistent")
  check.add_argument("dir", help="sweep output folder")
  check.add_argument("--partial", action="store_true",
                     help="a sweep in progress: check the tables there are, count the missing")

  compare = sub.add_parser(
      "compare", help="two sweep folders setup by setup: grid means of each measure, their "
      "difference, and the share of pairs whose cells agree within --sigmas combined SEs",
      formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  compare.add_argument("a", help="sweep folder A (the baseline)")
  compare.add_argument("b", help="sweep folder B (differences are B - A)")
  compare.add_argument("--sigmas", type=float, default=3.0, help="agreement band in SEs")
  compare.add_argument("--out", help="also write the table here (CSV)")

  cal = sub.add_parser(
      "calibrate", formatter_class=argparse.ArgumentDefaultsHelpFormatter,
      help="chain formation at reduced size for model variants, scored against the thesis",
      description="Runs the chain-formation design (strategies x robot counts x grid x seeds) "
      "for a set of model variants in one compiled batch per robot count, and scores each "
      "variant claim by claim (C1-C7, D1-D8) against what the thesis reports; B1 (an explorer's "
      "circle around the nest) and B2 (a lone chain of three turning) from scripted scenes. "
      "Resumable; docs/calibration.md.")
  cal.add_argument("--variants", default="defaults", choices=sorted(CALIBRATION_SETS),
                   help="defaults: the current model; compare: the first grid's model (v1) and "
                   "the current one; sensitivity: v1 and every option changed one at a time; "
                   "sensitivity-defaults: the same around the current model")
  cal.add_argument("--vary", action="append", metavar="NAME=VALUE[+NAME=VALUE...]",
                   help="add, beside the set, its first variant with this reading (--model "
                   "names) or parameter (--param names) changed; several joined by + make one "
                   "variant that changes them together (repeatable: one variant each)")
  cal.add_argument("--vary-only", action="store_true",
                   help="run and score only the --vary variants, not the set they are varied "
                   "from (its first variant stays their base): a reading whose base has been "
                   "scored before, at the device time of the reading alone")
  cal.add_argument("--physics", action="append", metavar="NAME=VALUE",
                   help="a physics setting for every variant of the run (repeatable; "
                   "substeps=S alone sets the timestep to t_control / S); "
                   "defaults: " + ", ".join(f"{f.name}={getattr(Physics(), f.name)}"
                                            for f in dataclasses.fields(Physics)))
  cal.add_argument("--seeds", type=parse_seeds, default="0-19", help="seeds per cell")
  cal.add_argument("--steps", type=int, default=10_000, help="control steps per trial")
  cal.add_argument("--robots", type=parse_list(int, "--robots"), default="5,10",
                   help="group sizes (the claims compare 5 and 10)")
  cal.add_argument("--grid", type=parse_list(float, "--grid"),
                   default=",".join(map(str, GRID_PROBABILITIES)),
                   help="probabilities for both axes")
  cal.add_argument("--measure", default="any_lit", choices=("any_lit", "connected"),
                   help="distance of the D claims: farthest lit member (the thesis's 'farthest "
                   "member of a chain'), or farthest member linked to the nest")
  cal.add_argument("--b1-seeds", type=int, default=8, help="seeds of the B1 scene (B2: 2)")
  cal.add_argument("--goal-seeds", type=int, default=0,
                   help="beside the score, goal search for every variant: the twelve setups the "
                   "thesis reports (static and aligning at 180-270 cm, moving at 180-405 cm; 10 "
                   "robots) on --grid, this many seeds a cell, scored as G1-G5 into goal.md, "
                   "goal-score.csv and goal-score.png (0: none)")
  cal.add_argument("--goal-only", action="store_true",
                   help="run only the goal-search check of --goal-seeds (no chain formation, no "
                   "score)")
  cal.add_argument("--batch", type=int, help="trials per compiled batch (default: as for "
                   "sweep)")
  cal.add_argument("--chunk", type=int, help="trials per chunk (default: the batch)")
  cal.add_argument("--out", help="output folder (default: results/tmp/calibration/<variants>)")
  cal.add_argument("--from-sweep", metavar="SWEEP_DIR",
                   help="run nothing but the B1 and B2 scenes: score the chain-formation tables "
                   "of a sweep folder (results/sweep, say) as one variant, at the parameters its "
                   "manifest recorded (default --out: results/tmp/calibration/<its name>)")
  cal.add_argument("--score-only", action="store_true",
                   help="run nothing: score the variants whose chunks in --out cover every robot "
                   "count (an interrupted run, say), with B1 measured at the parameters the folder "
                   "recorded")

  rep = sub.add_parser("replay", help="one trial of a sweep folder again, alone, to the bit",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  rep.add_argument("dir", help="sweep output folder")
  rep.add_argument("--setup", required=True, help="setup id, e.g. goal_search-moving-d180")
  rep.add_argument("--cell", required=True, type=parse_list(float, "--cell"),
                   metavar="P_EXPL_CHAIN,P_CHAIN_EXPL", help="the trial's probability pair")
  rep.add_argument("--seed", required=True, type=int, help="the trial's seed")
  rep.add_argument("--snapshot", metavar="PNG", help="also draw the trial (and its timeline "
                   "beside it) to this PNG")

  snap = sub.add_parser("snapshot", help="top-down pictures of one trial (PNG)",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  snap.add_argument("--strategy", default="moving", choices=STRATEGIES,
                    help="chain strategy")
  snap.add_argument("--robots", type=int, default=5, help="group size")
  snap.add_argument("--prey-distance", type=float, default=None,
                    help="cm from the nest's edge to the prey's edge (none: no prey)")
  snap.add_argument("--steps", type=int, default=3000, help="control steps, 0.1 s each")
  snap.add_argument("--seed", type=int, default=0, help="seed of the placement and every draw")
  snap.add_argument("--p-expl-chain", type=float, default=0.01, help="P expl->chain")
  snap.add_argument("--p-chain-expl", type=float, default=0.001, help="P chain->expl")
  snap.add_argument("--obstacles", type=int, default=0,
                    help="static obstacles drawn from the seed (swarmjax.sim.arena)")
  snap.add_argument("--dynamic-prey", action="store_true",
                    help="prey that comes and goes at --prey-distance (swarmjax.sim.prey)")
  snap.add_argument("--param", action="append", metavar="NAME=VALUE",
                    help="override a model parameter (repeatable; as sweep's: arena=square, "
                    "arena_size=3, r_obstacle=0.2, ...)")
  snap.add_argument("--panels", type=int, default=5, help="snapshots, evenly spaced in time")
  snap.add_argument("--overwrite", action="store_true",
                    help="replace a picture committed to git")
  snap.add_argument("--out", default=os.path.join(SCRATCH, "trial.png"),
                    help="PNG of the panels; the diagnostics over time go beside it, "
                    "as <name>-timeline.png")
  return parser


def sweep_config(args):
  from swarmjax.runs.design import SweepConfig
  values = {}
  if args.preset is not None:
    if args.preset not in PRESETS:
      raise ValueError(f"unknown preset {args.preset!r}; choose from {', '.join(PRESETS)}")
    values.update(PRESETS[args.preset])
  for option, field in (("experiment", "experiments"), ("strategy", "strategies"),
                        ("robots", "robots"), ("group_sizes", "group_sizes"),
                        ("failure_rates", "failure_rates"),
                        ("obstacle_counts", "obstacle_counts"),
                        ("prey_distance", "prey_distances_cm"),
                        ("seeds", "seeds"), ("steps", "steps"), ("grid", "grid")):
    if getattr(args, option) is not None:
      values[field] = getattr(args, option)
  params = Params(**parse_overrides(args.param, Params, "param"))
  physics = physics_overrides(args.physics, params)
  model = Model(**parse_overrides(args.model, Model, "model"))
  return SweepConfig(params=params, physics=physics, model=model, **values)


def parse_shard(text: str) -> tuple:
  """'I/K' -> (I, K)."""
  index, sep, count = text.partition("/")
  try:
    return int(index), int(count)
  except ValueError:
    raise ValueError(f"--shard {text!r}: expected I/K, e.g. 0/4") from None


def start_distributed(args) -> None:
  """Joins a jax.distributed job when --coordinator is given (before any computation)."""
  if args.coordinator is None:
    if args.num_processes != 1 or args.process_id != 0:
      raise ValueError("--num-processes and --process-id need --coordinator")
    return
  if args.num_processes < 1 or not 0 <= args.process_id < args.num_processes:
    raise ValueError(f"--process-id must lie in [0, {args.num_processes}) and --num-processes "
                     "must be >= 1")
  import jax
  jax.distributed.initialize(coordinator_address=args.coordinator,
                             num_processes=args.num_processes, process_id=args.process_id)


CACHE_DIR = os.path.join(os.path.expanduser("~"), ".cache", "swarmjax", "jax")


def use_compilation_cache() -> None:
  """Keeps compiled programs on disk (JAX's persistent cache, in CACHE_DIR unless
  JAX_COMPILATION_CACHE_DIR names another), so a second run of a command skips its compiles;
  SWARMJAX_NO_CACHE=1 turns it off."""
  if os.environ.get("SWARMJAX_NO_CACHE") or os.environ.get("JAX_COMPILATION_CACHE_DIR"):
    return
  import jax
  jax.config.update("jax_compilation_cache_dir", CACHE_DIR)


# Where commands write unless told otherwise: ignored by git, so no default touches a committed
# results folder.
SCRATCH = os.path.join("results", "tmp")
# Exit statuses of `swarmjax sweep` (and 2 for refused input, 130 for a second Ctrl-C).
SWEEP_EXIT = {"complete": 0, "waiting": 0, "interrupted": 3, "time_limit": 4}
EXIT_HELP = ("exit status: 0 complete (or, under --coordinator, this process's share done); 2 "
             "input refused before any compute; 3 interrupted by Ctrl-C (what finished is kept: "
             "rerun to carry on); 4 stopped at --time-limit (rerun to carry on); 130 a second "
             "Ctrl-C (the batch in flight is lost)")


def main(argv=None) -> int:
  parser = build_parser()
  args = parser.parse_args(argv)
  if args.command in ("sweep", "calibrate", "snapshot"):
    use_compilation_cache()
  try:
    if args.command == "sweep":
      from swarmjax.runs.sweep import run_sweep
      config, shard = sweep_config(args), None
      if args.shard is not None:
        index, count = parse_shard(args.shard)
        shard = {"index": index, "count": count, "design_seeds": list(config.seeds)}
        config = config.shard(index, count)
      start_distributed(args)
      status = run_sweep(config, args.out, overwrite=args.overwrite, chunk=args.chunk,
                         progress=not args.quiet, report=not args.no_report,
                         time_limit=args.time_limit, batch=args.batch, shard=shard,
                         segment=args.segment)
      if status == "complete":
        print(f"tables and figures in {args.out}")
      else:
        print(f"unfinished ({status}): rerun the same command to carry on ({args.out})")
      return SWEEP_EXIT[status]
    elif args.command == "report":
      from swarmjax.analysis.report import write_report
      if not os.path.isdir(args.dir):
        raise ValueError(f"{args.dir!r} is not a folder")
      refuse_committed([os.path.join(args.dir, "report.md"), os.path.join(args.dir, "figures")],
                       args.overwrite)
      print(write_report(args.dir))
    elif args.command == "merge":
      from swarmjax.runs.merge import merge_shards
      design = merge_shards(args.shards, args.out, report=not args.no_report)
      print(f"{len(args.shards)} shards joined: {len(design.setups())} setups x "
            f"{len(design.trials())} trials in {args.out}")
    elif args.command == "check":
      return check(args.dir, args.partial)
    elif args.command == "compare":
      compare(args)
    elif args.command == "snapshot":
      snapshot(args)
    elif args.command == "replay":
      return replay(args)
    elif args.command == "calibrate":
      calibrate(args)
  except ValueError as error:
    print(f"swarmjax {args.command}: error: {error}", file=sys.stderr)
    return 2
  except KeyboardInterrupt:
    print(f"swarmjax {args.command}: stopped at once; what was finished is kept; run the same "
          "command again to carry on", file=sys.stderr)
    return 130
  except BrokenPipeError:  # the reader went away (`| head`): nothing is wrong with the run
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0
  return 0


def run() -> None:
  """The ``swarmjax`` command: ``main``, and its exit status. After an interrupted sweep,
  everything finished is written, so a second Ctrl-C during the interpreter's teardown (which
  puts back the default handler) is ignored rather than ending the process by the signal instead
  of with the interrupted run's status."""
  status = main()
  if status == SWEEP_EXIT["interrupted"]:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
  sys.exit(status)


if __name__ == "__main__":
  run()
