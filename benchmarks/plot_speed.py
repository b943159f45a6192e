"""The speed record as a figure: every GPU run of the 10-robot goal-search benchmark in
``results/bench`` against the day it ran, by card, with the 400 trials/s target.

    python -m benchmarks.plot_speed [--bench results/bench] [--out results/bench/speed-history.png]

Reads the JSONs that ``bench.py`` writes (10 robots, moving, goal search; runs of at least 1,000
steps and a batch of at least 1,024, so that the rate at 10,000 steps can be read off: the
cost per trial-step does not depend on the horizon). A filled marker is a run of 10,000
steps, a hollow one a shorter run scaled to 10,000; the line is the best rate so far. Levers that
were measured and rejected are points too: the figure shows runs, not defaults.
"""

import argparse
import datetime
import glob
import json
import os

CARDS = {"NVIDIA H100 80GB HBM3": ("H100", "tab:blue"), "NVIDIA H200": ("H200", "tab:orange")}
TARGET = 400.0  # trials/s at 10,000 steps on one H100: the speed target


def runs(bench_dir: str) -> list:
  """(time, card, trials/s at 10,000 steps, measured at 10,000 steps?, batch) of each run."""
  found = []
  for path in sorted(glob.glob(os.path.join(bench_dir, "*-gpu-n10-*.json"))):
    with open(path) as f:
      r = json.load(f)
    setup = r["setup"]
    if (r["device"] not in CARDS or setup["n_robots"] != 10 or setup["strategy"] != "moving"
        or not setup.get("prey_distance_m") or r["steps"] < 1000 or r["batch"] < 1024):
      continue
    when = datetime.datetime.fromisoformat(r["date"])
    found.append((when, r["device"], r["trials_per_s"] * r["steps"] / 10_000,
                  r["steps"] == 10_000, r["batch"]))
  return found


def plot(found: list, path: str) -> None:
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  import matplotlib.ticker

  fig, ax = plt.subplots(figsize=(8, 4.2))
  for device, (card, colour) in CARDS.items():
    for measured in (True, False):
      pts = [(w, rate) for w, d, rate, m, _ in found if d == device and m == measured]
      if pts:
        ax.scatter([w for w, _ in pts], [r for _, r in pts], s=28, color=colour,
                   facecolors=colour if measured else "none",
                   label=f"{card}, {'10,000 steps' if measured else 'scaled from fewer'}")
  ordered = sorted(found)
  best, line = 0.0, []
  for w, _, rate, _, _ in ordered:
    best = max(best, rate)
    line.append((w, best))
  ax.step([w for w, _ in line], [b for _, b in line], where="post", color="grey", lw=1,
          label="best so far")
  ax.axhline(TARGET, color="tab:red", ls="--", lw=1, label="target (H100)")
  ax.set_yscale("log")
  ax.set_yticks([20, 50, 100, 200, 400])
  ax.yaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
  ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
  ax.set_ylabel("trials/s at 10,000 steps")
  ax.set_title("10-robot goal search, one GPU: every benchmark run")
  ax.legend(fontsize=8, loc="upper left")
  fig.autofmt_xdate()
  fig.tight_layout()
  fig.savefig(path, dpi=110)
  plt.close(fig)


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  root = os.path.join(os.path.dirname(__file__), "..", "results", "bench")
  parser.add_argument("--bench", default=root, help="folder of bench.py's JSONs")
  parser.add_argument("--out", default=os.path.join(root, "speed-history.png"))
  args = parser.parse_args(argv)
  found = runs(args.bench)
  if not found:
    raise SystemExit(f"no 10-robot goal-search GPU runs in {args.bench}")
  plot(found, args.out)
  best = max(found, key=lambda r: r[2])
  print(f"{len(found)} runs; best {best[2]:.1f} trials/s at 10,000 steps "
        f"({CARDS[best[1]][0]}, batch {best[4]}, {best[0]:%Y-%m-%d}) -> {args.out}")


if __name__ == "__main__":
  main()
