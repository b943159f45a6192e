"""What a calibration folder holds: the score table, its figure, the per-cell table and the
goal-search table, written from trials."""

import math
import os

import numpy as np
import pandas as pd

from swarmjax.calibration.claims import MEASURES, cell_table, score_all
from swarmjax.calibration.goal import GOAL_ROBOTS
from swarmjax.calibration.goal_claims import BEST_CELLS, score_goal_all
from swarmjax.calibration.scenes import scenes
from swarmjax.checks import require
from swarmjax.runs.design import SweepConfig
from swarmjax.runs.schema import needed_in_time
from swarmjax.runs.storage import read_metadata, read_trials, recorded_metadata, write_text
from swarmjax.sim.model import STRATEGIES
from swarmjax.sim.physics import MAX_OVERLAP_M


def goal_table(trials: pd.DataFrame, horizon=None) -> pd.DataFrame:
  """Per variant and goal setup: the success rate of the best cell with its binomial SE (biased
  upwards by the choice), the best cell chosen on the even seeds and read on the odd ones, the
  mean over the cells, and where the trials carry the chains' diagnostics, at the best cell the
  mean share of directions reached and the share of trials whose chain had the members the
  prey's distance needs before the ``horizon`` (s; ``schema.needed_in_time``) (best_directions,
  best_needed). Rows in the order of STRATEGIES, then of the variants as they first appear (the
  same whether the trials come from a run or from chunks)."""
  rows = []
  order = trials.strategy.map(STRATEGIES.index)
  trials = trials.iloc[np.argsort(order.to_numpy(), kind="stable")]
  for (variant, strategy, label), sub in trials.groupby(["variant", "strategy",
                                                         "prey_distance_cm"], sort=False):
    rates = sub.groupby(["p_expl_chain", "p_chain_expl"])["success"].agg(["mean", "size"])
    best = rates["mean"].idxmax()
    p, n = rates.loc[best, "mean"], rates.loc[best, "size"]
    even = sub[sub.seed % 2 == 0].groupby(["p_expl_chain", "p_chain_expl"])["success"].mean()
    chosen = even.idxmax()
    odd = sub[(sub.seed % 2 == 1) & (sub.p_expl_chain == chosen[0])
              & (sub.p_chain_expl == chosen[1])]["success"]
    at_best = sub[(sub.p_expl_chain == best[0]) & (sub.p_chain_expl == best[1])]
    why = {}
    if (horizon is not None and "directions_reached" in sub
        and at_best["directions_reached"].notna().all()):
      why = {"best_directions": at_best["directions_reached"].mean(),
             "best_needed": needed_in_time(at_best["needed_chain_s"], horizon).mean()}
    rows.append({"variant": variant, "strategy": strategy, "prey_distance_cm": label,
                 "best": p, "best_se": math.sqrt(p * (1 - p) / n),
                 "best_pair": tuple(float(x) for x in best),
                 "held_out": odd.mean(), "held_out_n": len(odd), "grid_mean": sub.success.mean(),
                 "seeds": sub.seed.nunique(), **why})
  return pd.DataFrame(rows)


def _setup_markdown(table: pd.DataFrame, setups: list, cell) -> list:
  """Markdown lines of a variants x goal setups table of ``goal_table`` rows, ``cell`` (a row ->
  text) in each (strategy, prey label) of ``setups``, "-" where a variant has none."""
  lines = ["| variant | " + " | ".join(f"{s} {d} cm" for s, d in setups) + " |",
           "|---|" + "---|" * len(setups)]
  for variant, sub in table.groupby("variant", sort=False):
    rows = [sub[(sub.strategy == s) & (sub.prey_distance_cm == d)] for s, d in setups]
    lines.append(f"| {variant} | "
                 + " | ".join("-" if r.empty else cell(r.iloc[0]) for r in rows) + " |")
  return lines


def write_goal_outputs(out_dir: str, trials: pd.DataFrame, seconds: float) -> str:
  """goal.csv and goal.md (the table of goal_table), the G1-G5 score (goal-score.csv,
  goal-score.png and its table in goal.md) and success against the prey distance
  (goal-distance.png) of goal-search trials of ``seconds`` each, in ``out_dir``; returns goal.md's
  text."""
  card = ", ".join(sorted(set(trials["device"])))
  table = goal_table(trials, seconds)
  table.to_csv(os.path.join(out_dir, "goal.csv"), index=False)
  scores = score_goal_all(trials)
  scores.to_csv(os.path.join(out_dir, "goal-score.csv"), index=False)
  n_cells = trials.groupby(["p_expl_chain", "p_chain_expl"]).ngroups
  setups = list(dict.fromkeys(zip(table.strategy, table.prey_distance_cm)))
  lines = ["# Goal search against the thesis (G1-G5)", "",
           f"{GOAL_ROBOTS} robots, {seconds:,.0f} s, {n_cells} cells, {table.seeds.max()} seeds "
           f"a cell, on {card}. Items and their tests: docs/calibration.md.", "",
           "| variant | items held | held |", "|---|---|---|"]
  for variant, sub in scores.groupby("variant", sort=False):
    lines.append(f"| {variant} | **{int(sub.holds.sum())}** of {len(sub)} | "
                 + " ".join(f"{c} {i}" for c, i, h in zip(sub.claim, sub.item, sub.holds) if h)
                 + " |")
  for variant, sub in scores.groupby("variant", sort=False):
    lines += ["", f"## {variant}", "", "| claim | item | value | SE | thesis | holds | detail |",
              "|---|---|---|---|---|---|---|"]
    lines += [f"| {r.claim} | {r.item} | {r.value:.2f} | {r.se:.2f} | {r.thesis} | "
              f"{'yes' if r.holds else 'no'} | {r.detail} |" for r in sub.itertuples()]
  lines += ["", "Best cell (biased upwards) +- binomial SE / held out (the best cell on the even "
            "seeds, read on the odd ones) / grid mean:", ""]
  lines += _setup_markdown(table, setups, lambda r: f"{r.best:.0%} +- {r.best_se:.0%} / "
                           f"{r.held_out:.0%} / {r.grid_mean:.0%}")
  if "best_directions" in table:
    lines += ["", "Why the best cell's trials end as they do (docs/model.md, \"Diagnostics\"): the "
              "mean share of the 36 directions round the nest that its chains reached / the share "
              "of its trials with a chain of the members the prey's distance needs:", ""]
    lines += _setup_markdown(table, setups, lambda r: "-" if pd.isna(r.best_directions) else
                             f"{r.best_directions:.0%} / {r.best_needed:.0%}")
  text = "\n".join(lines) + "\n"
  write_text(text, os.path.join(out_dir, "goal.md"))
  score_figure(scores.assign(claim=scores.claim + " " + scores.item),
               os.path.join(out_dir, "goal-score.png"),
               title="goal-search items that hold (green); cell text: the measured value")
  goal_distance_figure(table, os.path.join(out_dir, "goal-distance.png"))
  return text


def goal_distance_figure(table: pd.DataFrame, path: str) -> None:
  """Success against the prey distance, a column per strategy: the best cell with its binomial
  SE beside the thesis's best cell (above; x for "about", a triangle for "at least"), and the
  grid mean (below), a line per variant of a ``goal_table``; the first variant (the run's base)
  drawn black."""
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  strategies = [s for s in STRATEGIES if s in set(table.strategy)]
  variants = list(dict.fromkeys(table.variant))
  colours = plt.get_cmap("tab10" if len(variants) <= 11 else "tab20")
  fig, axes = plt.subplots(2, len(strategies), figsize=(4.2 * len(strategies), 6.6),
                           sharex=True, sharey=True, squeeze=False, constrained_layout=True)
  for j, strategy in enumerate(strategies):
    for k, variant in enumerate(variants):
      sub = table[(table.strategy == strategy) & (table.variant == variant)]
      sub = sub.sort_values("prey_distance_cm")
      style = (dict(color="black", lw=2.2, zorder=3) if k == 0
               else dict(color=colours((k - 1) % colours.N), lw=1.1, alpha=0.85))
      axes[0, j].errorbar(sub.prey_distance_cm, sub.best, yerr=sub.best_se, marker="o", ms=3,
                          capsize=2, label=variant, **style)
      axes[1, j].plot(sub.prey_distance_cm, sub.grid_mean, marker="o", ms=3, **style)
    for kind, marker in (("about", "x"), ("at least", "^")):
      thesis = [(label, value) for _, s, label, k, value in BEST_CELLS
                if s == strategy and k == kind]
      if thesis:
        axes[0, j].plot(*zip(*thesis), marker, color="red", ms=8, mew=2, zorder=4,
                        fillstyle="none", label=f"the thesis: {kind}")
    axes[0, j].set_title(f"{strategy}: best cell", fontsize=10)
    axes[1, j].set_title(f"{strategy}: grid mean", fontsize=10)
    for ax in axes[:, j]:
      ax.set_xlabel("prey distance label (cm)")
      ax.set_ylim(0, 1.02)
      ax.grid(alpha=0.3)
  for ax in axes[:, 0]:
    ax.set_ylabel("success rate within the horizon")
  handles, labels = axes[0, -1].get_legend_handles_labels()  # moving has both thesis kinds
  fig.legend(handles, labels, loc="outside lower center", ncol=min(4, len(labels)), fontsize=7)
  fig.suptitle("goal search against the prey distance, per variant (best cell +- binomial SE; "
               "red: the thesis's best cell)", fontsize=10)
  fig.savefig(path, dpi=120)
  plt.close(fig)


def write_outputs(out_dir: str, cells: pd.DataFrame, measure: str, measured: dict,
                  meta: dict) -> pd.DataFrame:
  """cells.csv, score.csv, score.md and score.png in ``out_dir``; returns the score table.

  measured: variant name -> scenes(); meta: card, commit, seeds, steps.
  """
  cells.to_csv(os.path.join(out_dir, "cells.csv"), index=False)
  scores = score_all(cells, measure)
  scores.to_csv(os.path.join(out_dir, "score.csv"), index=False)
  other = next(m for m in MEASURES if m != measure)
  other_held = score_all(cells, other).groupby("variant")["holds"].sum()
  variants = list(dict.fromkeys(cells["variant"]))
  robots = " and ".join(str(n) for n in sorted(set(cells["n_robots"])))
  lines = ["# Calibration: chain formation against the thesis (section 4.2)", "",
           f"{meta['seeds']} seeds per cell, {meta['steps']:,} steps, {meta['grid']} x "
           f"{meta['grid']} grid, {robots} robots, {cells['strategy'].nunique()} strategies; "
           f"distance measure: `{measure}`; "
           f"ran on {meta['device']} at commit {meta['commit']}. Claims and their tests: "
           f"docs/calibration.md. Deepest overlap: of two bodies in any trial, against the "
           f"{MAX_OVERLAP_M * 1000:g} mm bound.", "",
           f"| variant | claims held | held with the `{other}` measure | B1: s per circle "
           "(thesis 10-15) | B2: circles in 300 s (thesis ~1) | deepest overlap | held |",
           "|---|---|---|---|---|---|---|"]
  for v in variants:
    sub = scores[scores.variant == v]
    if v in measured:
      (t, t_se, radius), (turns, turns_se, _) = measured[v]["B1"], measured[v]["B2"]
      b1, b2 = f"{t:.1f} +- {t_se:.2f} (radius {radius:.2f} m)", f"{turns:.2f} +- {turns_se:.2f}"
    else:
      b1 = b2 = "not measured"
    lines.append(f"| {v} | **{int(sub.holds.sum())}** of {len(sub)} | {int(other_held[v])} | "
                 f"{b1} | {b2} | {overlap_text(cells[cells.variant == v])} | "
                 f"{' '.join(c for c, h in zip(sub.claim, sub.holds) if h)} |")
  for v in variants:
    lines += ["", f"## {v}", "", "| claim | value | SE | holds | detail |", "|---|---|---|---|---|"]
    for row in scores[scores.variant == v].itertuples():
      lines.append(f"| {row.claim} | {row.value:.3g} | {row.se:.2g} | "
                   f"{'yes' if row.holds else 'no'} | {row.detail} |")
  write_text("\n".join(lines) + "\n", os.path.join(out_dir, "score.md"))
  score_figure(scores, os.path.join(out_dir, "score.png"))
  return scores


def score_sweep(sweep_dir: str, out_dir: str, measure: str = "any_lit",
                b1_seeds: int = 8) -> pd.DataFrame:
  """Scores a sweep folder's chain-formation tables as one variant (named after the folder),
  with B1 and B2 measured at the Params and Physics its manifest recorded, and its goal-search
  tables (G1-G5) where it has any; writes write_outputs' and write_goal_outputs' files into
  ``out_dir`` and returns the chain-formation score table. Nothing is run but the two scenes."""
  recorded = recorded_metadata(sweep_dir)
  require(recorded is not None, f"{sweep_dir!r} has no sweep.json: not a sweep folder")
  config = SweepConfig.from_json(recorded["config"])
  everything = read_trials(sweep_dir)
  name = os.path.basename(os.path.normpath(sweep_dir))
  os.makedirs(out_dir, exist_ok=True)
  goal = everything[everything["experiment"] == "goal_search"]
  if not goal.empty:
    devices = {s: ", ".join(read_metadata(os.path.join(sweep_dir, f"{s}.parquet"))["devices"])
               for s in goal["setup_id"].unique()}
    write_goal_outputs(out_dir, goal.assign(variant=name, device=goal.setup_id.map(devices)),
                       config.steps * config.params.t_control)
  trials = everything[everything["experiment"] == "chain_formation"]
  require(not trials.empty, f"{sweep_dir!r} holds no finished chain-formation table yet")
  require("max_distance_any_m" in trials.columns or measure == "connected",
          f"{sweep_dir!r}'s tables predate the any-lit distance: use --measure connected")
  tables = [read_metadata(os.path.join(sweep_dir, f"{sid}.parquet"))
            for sid in sorted(trials["setup_id"].unique())]
  meta = {"seeds": trials["seed"].nunique(), "steps": config.steps,
          "grid": trials["p_expl_chain"].nunique(),
          "commit": ", ".join(sorted({c[:7] for t in tables for c in t.get("commits", ["?"])})),
          "device": ", ".join(sorted({d for t in tables for d in t.get("devices", ["?"])}))}
  measured = {name: scenes(config.params, config.physics, b1_seeds)}
  return write_outputs(out_dir, cell_table(trials.assign(variant=name)), measure, measured, meta)


def overlap_text(cells: pd.DataFrame) -> str:
  """Deepest overlap per robot count of one variant's cells, flagged beyond MAX_OVERLAP_M."""
  if "max_penetration_mm" not in cells.columns:
    return "not recorded"
  deepest = cells.groupby("n_robots")["max_penetration_mm"].max()
  text = ", ".join(f"{mm:.2f} mm ({n} robots)" for n, mm in deepest.items())
  return text + (" **beyond the bound**" if deepest.max() > MAX_OVERLAP_M * 1000 else "")


def cell_text(value: float) -> str:
  """A claim's value as the score figure prints it: three significant digits (so that 1.39
  against D8's floor of 1.4 does not read as 1.4), whole numbers from 100 up, '-' if untested."""
  if not np.isfinite(value):
    return "-"
  return f"{value:.0f}" if abs(value) >= 100 else f"{value:.3g}"


def score_figure(scores: pd.DataFrame, path: str,
                 title: str = "claims that hold (green) per variant; cell text: the measured value"
                 ) -> None:
  """Claims (columns, in their order) x variants (rows): green where a claim holds, with the
  measured value."""
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  variants = list(dict.fromkeys(scores["variant"]))
  claims = list(dict.fromkeys(scores["claim"]))
  held = np.array([[bool(scores[(scores.variant == v) & (scores.claim == c)].holds.iloc[0])
                    for c in claims] for v in variants])
  wide = max(len(c) for c in claims) > 4  # item names: rotate the labels
  fig, ax = plt.subplots(figsize=(1.0 + 0.62 * len(claims), 0.9 + 0.42 * len(variants)
                                  + (1.6 if wide else 0)),
                         constrained_layout=True)
  ax.imshow(held, cmap=matplotlib.colors.ListedColormap(["#f4a6a6", "#9fd89f"]), vmin=0, vmax=1,
            aspect="auto")
  for i, v in enumerate(variants):
    for j, c in enumerate(claims):
      value = scores[(scores.variant == v) & (scores.claim == c)].value.iloc[0]
      ax.text(j, i, cell_text(value), ha="center", va="center", fontsize=7)
  ax.set_xticks(range(len(claims)), claims, rotation=60 if wide else 0,
                ha="right" if wide else "center", fontsize=7 if wide else None)
  ax.set_yticks(range(len(variants)),
                [f"{v} ({int(h.sum())}/{len(claims)})" for v, h in zip(variants, held)])
  ax.set_title(title, fontsize=9)
  fig.savefig(path, dpi=130)
  plt.close(fig)
