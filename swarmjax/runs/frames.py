"""Trial tables from outcomes: one row per trial in the columns of ``swarmjax.runs.schema``."""

import numpy as np
import pandas as pd

from swarmjax.runs.design import table_name
from swarmjax.runs.schema import conform
from swarmjax.sim.codes import State
from swarmjax.sim.controller import Cond
from swarmjax.sim.metrics import Outcome
from swarmjax.sim.setup import Setup


def outcome_frame(setup: Setup, seeds, p_expl_chain, p_chain_expl, outcome: Outcome,
                  prey_label_cm=None, experiment=None, failure_rate=0.0) -> pd.DataFrame:
  """One row per trial, in the sweep tables' columns (``schema.TRIAL``): the setup, its
  inputs and its measures (SI units; ``prey_distance_cm`` is the prey's label, by default its
  distance in cm; ``experiment`` a name of swarmjax.runs.design.EXPERIMENTS, by default the thesis's
  experiment with or without a prey; ``failure_rate`` the trials' robot failures per robot and
  second)."""
  if experiment is None:
    experiment = "goal_search" if setup.has_prey else "chain_formation"
  seeds = np.asarray(seeds)
  counts = np.asarray(outcome.state_counts)
  if setup.has_prey and prey_label_cm is None:
    prey_label_cm = round(setup.prey_distance * 100, 6)
  frame = pd.DataFrame({
      "setup_id": table_name(experiment, setup.strategy, setup.n_robots,
                             prey_label_cm if setup.has_prey else None, failure_rate,
                             setup.n_obstacles),
      "experiment": experiment,
      "strategy": setup.strategy,
      "n_robots": setup.n_robots,
      "prey_distance_cm": np.nan if prey_label_cm is None else float(prey_label_cm),
      "failure_rate": float(failure_rate),
      "n_obstacles": setup.n_obstacles,
      "prey_distance_m": np.nan if setup.prey_distance is None else setup.prey_distance,
      "p_expl_chain": np.broadcast_to(np.asarray(p_expl_chain, float), seeds.shape),
      "p_chain_expl": np.broadcast_to(np.asarray(p_chain_expl, float), seeds.shape),
      "seed": seeds,
      "n_chains": outcome.n_chains,
      "max_distance_m": outcome.max_distance,
      "chain_length": outcome.chain_length,
      "success": outcome.success,
      "completion_time_s": outcome.completion_time,
      "prey_found": outcome.prey_found,
      "prey_wait_s": outcome.prey_wait,
      "max_penetration_m": outcome.max_penetration,
      "nan": outcome.nan,
      "placement_failed": outcome.placement_failed,
  })
  for state in State:
    frame[f"final_{state.name.lower()}"] = counts[:, state]
  frame = frame.assign(**diagnostic_columns(outcome))
  return conform(frame)


def diagnostic_columns(outcome: Outcome) -> dict:
  """The per-trial diagnostics as named columns (docs/model.md, "Diagnostics")."""
  columns = {"max_distance_any_m": outcome.max_distance_any, "n_lit": outcome.n_lit,
             "n_connected": outcome.n_connected, "lit_mean": outcome.lit_mean,
             "connected_mean": outcome.connected_mean, "link_breaks": outcome.link_breaks,
             "chain_length_max": outcome.chain_length_max,
             "needed_chain_s": outcome.needed_chain_time, "chains_mean": outcome.chains_mean,
             "chains_started": outcome.chains_started,
             "directions_reached": outcome.directions_reached}
  for state in State:
    columns[f"time_{state.name.lower()}"] = np.asarray(outcome.state_time)[:, state]
  for cond in Cond:
    columns[f"changes_{cond.name.lower()}"] = np.asarray(outcome.transitions)[:, cond]
  return columns
