"""The chain-formation claims C1-C7 and D1-D8: each a test of a variant's per-cell table,
with its measured value, standard error and verdict."""

import dataclasses
import math
import warnings
from typing import Callable

import numpy as np
import pandas as pd

from swarmjax.checks import require
from swarmjax.runs.schema import DIAGNOSTICS_ADDED
from swarmjax.sim.model import STRATEGIES

CM = 100.0


MEASURES = {"connected": "max_distance_m", "any_lit": "max_distance_any_m"}
DIAGNOSTICS = ("n_lit", "n_connected", "lit_mean", "connected_mean", "link_breaks",
               "chain_length_max", "chains_mean", "chains_started")


def cell_table(trials: pd.DataFrame) -> pd.DataFrame:
  """Per (variant, strategy, n_robots, p_expl_chain, p_chain_expl): mean, sd and SE over seeds
  of the number of chains and of the distance (cm) under each measure of MEASURES
  (``distance``: connected members, ``distance_any_lit``), and the diagnostics' means."""
  keys = ["variant", "strategy", "n_robots", "p_expl_chain", "p_chain_expl"]
  t = trials.assign(**{("distance" if m == "connected" else f"distance_{m}"): trials[c] * CM
                       for m, c in MEASURES.items()})
  measured = ["n_chains"] + [c for c in t.columns if c.startswith("distance")]
  g = t.groupby(keys)
  out = g[measured].mean().rename(columns={"n_chains": "chains"})
  sd = g[measured].std().rename(columns={"n_chains": "chains"})
  out = out.join(sd.add_suffix("_sd"))
  out["n"] = g.size()
  for column in measured:
    name = "chains" if column == "n_chains" else column
    out[f"{name}_se"] = out[f"{name}_sd"] / np.sqrt(out["n"])
  extra = [c for c in t.columns if c in DIAGNOSTICS or c.startswith("time_")]
  # A cell some of whose trials predate the chains' diagnostics (a run resumed from older chunks)
  # has no mean of them, rather than the mean of the newer trials alone.
  means = g[extra].mean()
  added = [c for c in extra if c in DIAGNOSTICS_ADDED]
  means[added] = means[added].mask(t[added].isna().groupby([t[k] for k in keys]).any())
  out = out.join(means)
  if "max_penetration_m" in t.columns:
    out["max_penetration_mm"] = g["max_penetration_m"].max() * 1000
  return out.reset_index()


def with_measure(cells: pd.DataFrame, measure: str) -> pd.DataFrame:
  """``cells`` whose ``distance`` columns hold the distance under ``measure``."""
  if measure == "connected":
    return cells
  suffix = f"distance_{measure}"
  return cells.assign(distance=cells[suffix], distance_sd=cells[f"{suffix}_sd"],
                      distance_se=cells[f"{suffix}_se"])


def _grid(cells, strategy, n, column="distance"):
  """(10, 10) array over (p_expl_chain rows, p_chain_expl columns), sorted ascending."""
  sub = cells[(cells.strategy == strategy) & (cells.n_robots == n)]
  return sub.pivot(index="p_expl_chain", columns="p_chain_expl", values=column)


def _spearman(x, y) -> float:
  return float(pd.Series(x).rank().corr(pd.Series(y).rank()))


def _fraction(mask) -> tuple:
  """(fraction, binomial SE) of a boolean array."""
  f = float(np.mean(mask))
  return f, math.sqrt(f * (1 - f) / max(np.size(mask), 1))


@dataclasses.dataclass(frozen=True)
class Claim:
  """One checkable claim: id, what the thesis reports, how it is tested here, the test."""

  id: str
  thesis: str
  test: str
  fn: Callable  # cells -> (value, se, detail, holds)


def _c1(c):
  sub = c[c.strategy.isin(["static", "aligning"])]
  value, se = _fraction((sub.chains >= 0.5) & (sub.chains <= 3.5))
  return value, se, f"cell means {sub.chains.min():.2f}-{sub.chains.max():.2f}", value >= 0.95


def _c2(c):
  a, b = (c[c.strategy == s].sort_values(["n_robots", "p_expl_chain", "p_chain_expl"])
          for s in ("static", "aligning"))
  diff = np.abs(a.chains.to_numpy() - b.chains.to_numpy())
  se = math.sqrt(float((a.chains_se.to_numpy()**2 + b.chains_se.to_numpy()**2).sum())) / len(diff)
  return float(diff.mean()), se, "mean |static - aligning| over cells", diff.mean() <= 0.5


def _c3(c):
  values, details, ok = [], [], True
  for s in ("static", "aligning"):
    g = _grid(c, s, 5, "chains")
    corner = g.loc[g.index >= 0.5, g.columns <= 0.002].to_numpy()
    values.append(corner.mean())
    top = np.unravel_index(np.nanargmax(g.to_numpy()), g.shape)
    details.append(f"{s}: max {g.to_numpy().max():.2f} at P e->c {g.index[top[0]]:g}, "
                   f"P c->e {g.columns[top[1]]:g}")
    ok &= bool(corner.mean() >= g.to_numpy().max() - 0.3 and 2.3 <= corner.mean() <= 3.7)
  se = _se_of(c, ("static", "aligning"), 5, lambda p_ec, p_ce: (p_ec >= 0.5) & (p_ce <= 0.002))
  return float(np.mean(values)), se, "; ".join(details), ok


def _se_of(c, strategies, n, where, column="chains"):
  sub = c[c.strategy.isin(strategies) & (c.n_robots == n)]
  sub = sub[where(sub.p_expl_chain, sub.p_chain_expl)]
  return float(np.sqrt((sub[f"{column}_se"]**2).sum()) / max(len(sub), 1))


def _c4(c):
  effects = {}
  for label, rows in (("high", lambda p: p >= 0.2), ("low", lambda p: p <= 0.005)):
    e = []
    for s in ("static", "aligning"):
      g = _grid(c, s, 5, "chains")
      g = g.loc[rows(g.index)]
      e.append(g.loc[:, g.columns <= 0.005].to_numpy().mean()
               - g.loc[:, g.columns >= 0.2].to_numpy().mean())
    effects[label] = float(np.mean(e))
  ok = abs(effects["high"]) >= 0.5 and abs(effects["low"]) <= 0.5 * abs(effects["high"])
  se = _se_of(c, ("static", "aligning"), 5, lambda a, b: (a >= 0.2) & ((b <= 0.005) | (b >= 0.2)))
  return effects["high"], 2 * se, (f"chains at P c->e <= 0.005 minus >= 0.2: {effects['high']:.2f} "
                                   f"where P e->c >= 0.2, {effects['low']:.2f} where <= 0.005"), ok


def _c5(c):
  five = c[(c.strategy == "moving") & (c.n_robots == 5)]
  ten = c[(c.strategy == "moving") & (c.n_robots == 10)]
  at_most_two, _ = _fraction(five.chains <= 2)
  one, se = _fraction((five.chains >= 0.75) & (five.chains <= 1.25))
  ten_in, _ = _fraction((ten.chains >= 0.75) & (ten.chains <= 2.25))
  return one, se, (f"5 robots: {at_most_two:.0%} of cells <= 2, {one:.0%} within 1 +- 0.25; "
                   f"10 robots: {ten_in:.0%} in [0.75, 2.25]"), \
      at_most_two >= 0.9 and one >= 0.25 and ten_in >= 0.9


def _c6(c):
  sub = c[(c.strategy == "moving") & (c.n_robots == 5) & (c.p_expl_chain <= 0.005)
          & (c.p_chain_expl <= 0.005)]
  sd, mean = float(sub.chains_sd.mean()), float(sub.chains.mean())
  se = float(sub.chains_sd.std(ddof=1) / math.sqrt(len(sub)))
  return sd, se, f"mean {mean:.2f} chains over the 9 cells", sd <= 0.5 and 0.75 <= mean <= 1.25


def _c7(c):
  d, ses, top = [], [], 0.0
  for s in ("static", "aligning"):
    a, b = (c[(c.strategy == s) & (c.n_robots == n)] for n in (5, 10))
    d.append(b.chains.mean() - a.chains.mean())
    ses.append(math.sqrt((a.chains_se**2).sum() + (b.chains_se**2).sum()) / len(a))
    top = max(top, float(b.chains.max()))
  return float(np.mean(d)), float(np.mean(ses)), f"largest 10-robot cell {top:.2f}", \
      float(np.mean(d)) <= 0.5 and top <= 3.7


def _range(strategy, ranges):
  def fn(c):
    details, ok, worst, se = [], True, 0.0, 0.0
    for n, (lo, hi) in ranges.items():
      sub = c[(c.strategy == strategy) & (c.n_robots == n)]
      low, high = float(sub.distance.min()), float(sub.distance.max())
      err = max(abs(low - lo) / lo, abs(high - hi) / hi)
      ok &= err <= 0.25
      if err >= worst:
        worst = err
        se = float(sub.distance_se.loc[sub.distance.idxmax()])
      details.append(f"{n} robots {low:.0f}-{high:.0f} cm (thesis {lo}-{hi})")
    return worst, se / min(hi for _, hi in ranges.values()), "; ".join(details), ok
  return fn


def _d4(c, draws: int = 200):
  """The largest (least negative) of the 12 rhos, and its SE from seed noise: the rho of that
  grid recomputed on ``draws`` copies of the cell means each shifted by a normal draw of its SE
  (a fixed generator, so the table is reproducible)."""
  rhos = []
  for s in STRATEGIES:
    for n in (5, 10):
      sub = c[(c.strategy == s) & (c.n_robots == n)]
      for p in ("p_expl_chain", "p_chain_expl"):
        rhos.append((_spearman(np.log(sub[p]), sub.distance), sub, p))
  worst, sub, p = max(rhos, key=lambda r: r[0])
  rng = np.random.default_rng(0)
  noisy = sub.distance.to_numpy() + rng.normal(size=(draws, len(sub))) * sub.distance_se.to_numpy()
  log_p = np.log(sub[p]).to_numpy()
  se = float(np.std([_spearman(log_p, y) for y in noisy], ddof=1))
  low = min(r[0] for r in rhos)
  return worst, se, f"Spearman rho of distance with log P: {low:.2f} to " \
      f"{worst:.2f} over 3 strategies x 2 sizes x 2 probabilities", worst < 0


def _d5(c):
  fractions = []
  for n in (5, 10):
    static = _grid(c, "static", n).to_numpy()
    for s in ("aligning", "moving"):
      f, se = _fraction(_grid(c, s, n).to_numpy() > static)
      fractions.append((f, se, f"{s} {n}: {f:.0%}"))
  worst = min(fractions)
  return worst[0], worst[1], ", ".join(x[2] for x in fractions), worst[0] >= 0.9


def _d6(c):
  ratios, wider, details = [], True, []
  for n in (5, 10):
    m, a = _grid(c, "moving", n).to_numpy(), _grid(c, "aligning", n).to_numpy()
    ratios.append(m.mean() / a.mean())
    level = 0.75 * a.max()
    wider &= (m >= level).sum() >= (a >= level).sum()
    details.append(f"{n} robots: moving/aligning {m.mean() / a.mean():.2f}, cells >= 0.75 x "
                   f"aligning's best: moving {(m >= level).sum()}, aligning {(a >= level).sum()}")
  se = _se_of(c, ("moving",), 10, lambda a, b: a > 0, "distance") / \
      c[(c.strategy == "aligning") & (c.n_robots == 10)].distance.mean()
  ok = all(0.85 <= r <= 1.25 for r in ratios) and wider
  return float(min(ratios)), se, "; ".join(details), ok


def _d7(c):
  m = c[(c.strategy == "moving") & (c.n_robots == 5) & np.isclose(c.p_chain_expl, 0.001)]
  s = c[(c.strategy == "static") & (c.n_robots == 5) & np.isclose(c.p_chain_expl, 0.001)]
  low = float(m.distance.min())
  se = float(m.distance_se.loc[m.distance.idxmin()])
  return low, se, f"static's lowest there {s.distance.min():.0f} cm", \
      low >= 144 and s.distance.min() <= 0.85 * low


def _d8(c):
  """The smallest of the three ratios of grid-mean distance (10 robots / 5), with its SE by the
  delta method from the cells' SEs."""
  ratios, ses = {}, {}
  for s in STRATEGIES:
    ma, mb = (c[(c.strategy == s) & (c.n_robots == n)].distance.mean() for n in (5, 10))
    se_a, se_b = (_se_of(c, (s,), n, lambda a, b: a > 0, "distance") for n in (5, 10))
    ratios[s] = mb / ma
    ses[s] = ratios[s] * math.sqrt((se_a / ma)**2 + (se_b / mb)**2)
  worst = min(ratios, key=ratios.get)
  return ratios[worst], ses[worst], ", ".join(f"{s} {r:.2f}" for s, r in ratios.items()), \
      all(1.4 <= r <= 2.4 for r in ratios.values())


CLAIMS = (
    Claim("C1", "mean number of chains in about [1, 3] in every cell, static and aligning",
          "share of cells (static, aligning; 5 and 10 robots) with a mean in [0.5, 3.5] >= 95%",
          _c1),
    Claim("C2", "static and aligning give very similar numbers of chains",
          "mean over cells of |static - aligning| <= 0.5 chains", _c2),
    Claim("C3", "most chains (about 3) at P c->e near 0.001 with P e->c near 1 (5 robots)",
          "static and aligning: mean of the cells P e->c >= 0.5, P c->e <= 0.002 within 0.3 of "
          "the grid's largest cell and in [2.3, 3.7]", _c3),
    Claim("C4", "P c->e changes the number of chains only where P e->c is high (5 robots)",
          "chains at P c->e <= 0.005 minus at >= 0.2: >= 0.5 in the rows P e->c >= 0.2, at most "
          "half that in the rows <= 0.005", _c4),
    Claim("C5", "moving: usually at most 2 chains, exactly 1 over a wide area; [1, 2] with 10",
          "5 robots: >= 90% of cells <= 2 and >= 25% within 1 +- 0.25; 10 robots: >= 90% of "
          "cells in [0.75, 2.25]", _c5),
    Claim("C6", "moving: at low values of both probabilities nearly always one chain",
          "5 robots, both P <= 0.005: mean sd of the number of chains <= 0.5, mean in "
          "[0.75, 1.25]", _c6),
    Claim("C7", "the number of chains does not grow with the group size",
          "static and aligning: grid mean with 10 robots minus with 5 <= 0.5, no 10-robot cell "
          "above 3.7", _c7),
    Claim("D1", "range of mean distance, static: 70-160 cm (5), 105-275 cm (10)",
          "lowest and highest cell mean each within 25% of the thesis's", _range(
              "static", {5: (70, 160), 10: (105, 275)})),
    Claim("D2", "range of mean distance, aligning: 90-210 cm (5), 160-390 cm (10)",
          "lowest and highest cell mean each within 25% of the thesis's", _range(
              "aligning", {5: (90, 210), 10: (160, 390)})),
    Claim("D3", "range of mean distance, moving: 90-210 cm (5), 160-420 cm (10)",
          "lowest and highest cell mean each within 25% of the thesis's", _range(
              "moving", {5: (90, 210), 10: (160, 420)})),
    Claim("D4", "distance is larger for smaller values of both probabilities",
          "Spearman rho of the cell means with log P e->c and with log P c->e < 0 for every "
          "strategy and size", _d4),
    Claim("D5", "aligning and moving reach farther than static in every cell",
          ">= 90% of cells, each of aligning and moving against static, 5 and 10 robots", _d5),
    Claim("D6", "aligning and moving reach about the same; moving stays high over a wider range",
          "grid-mean ratio moving/aligning in [0.85, 1.25] and at least as many moving cells "
          "above 0.75 x aligning's best, 5 and 10 robots", _d6),
    Claim("D7", "moving at P c->e = 0.001: >= 160 cm in every cell; static drops to ~120 cm",
          "5 robots: moving's lowest cell at P c->e 0.001 >= 144 cm (160 - 10%), static's "
          "lowest there <= 0.85 x that", _d7),
    Claim("D8", "distance grows about linearly with the number of robots",
          "grid-mean distance with 10 robots / with 5 in [1.4, 2.4] for every strategy", _d8),
)


def score(cells: pd.DataFrame, measure: str = "connected") -> pd.DataFrame:
  """The claims table of one variant's cells (cell_table): id, measured value, SE, detail,
  holds. ``measure``: which distance the D claims read (MEASURES)."""
  require(measure in MEASURES, f"measure must be one of {', '.join(MEASURES)}")
  cells = with_measure(cells, measure)
  rows = []
  for claim in CLAIMS:
    try:
      with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # means of empty slices: untestable
        value, se, detail, holds = claim.fn(cells)
      if not np.isfinite(value):
        raise ValueError
    except (ValueError, ZeroDivisionError, IndexError, KeyError):
      value, se, holds = math.nan, math.nan, False
      detail = "not testable: the design lacks the cells or sizes this claim reads"
    rows.append({"claim": claim.id, "value": float(value), "se": float(se), "detail": detail,
                 "holds": bool(holds), "thesis": claim.thesis, "test": claim.test})
  return pd.DataFrame(rows)


def score_all(cells: pd.DataFrame, measure: str = "connected") -> pd.DataFrame:
  """score() of every variant in ``cells``, stacked with a ``variant`` column (in order)."""
  frames = [score(sub, measure).assign(variant=name)
            for name, sub in cells.groupby("variant", sort=False)]
  return pd.concat(frames, ignore_index=True)
