"""Calibration: the model scored against what the thesis reports (docs/calibration.md).

A *variant* (``variants``) is a named record: a ``Model`` (readings, which travel as data: any
number of them share one compiled program) and overrides of ``Params`` (which shape the program:
one compile per distinct set). ``runner`` runs every variant over strategies x robot counts x the
probability grid x seeds as tasks of the one chunk runner; ``claims`` turns one variant's trials
into the table of claims C1-C7 and D1-D8, each with its measured value, standard error and
verdict; ``scenes`` measures B1 and B2 in scripted scenes; ``outputs`` writes a folder's tables
and figure.
"""

from swarmjax.calibration.claims import (
                                         CLAIMS,
                                         MEASURES,
                                         Claim,
                                         cell_table,
                                         score,
                                         score_all,
                                         with_measure,
)
from swarmjax.calibration.goal import GOAL_ROBOTS, GOAL_SETUPS
from swarmjax.calibration.goal_claims import goal_cells, score_goal, score_goal_all
from swarmjax.calibration.outputs import (
                                         cell_text,
                                         goal_table,
                                         overlap_text,
                                         score_figure,
                                         score_sweep,
                                         write_goal_outputs,
                                         write_outputs,
)
from swarmjax.calibration.runner import (
                                         normalized,
                                         own_folder,
                                         read_calibration_chunks,
                                         read_goal_chunks,
                                         recorded_config,
                                         run_calibration,
                                         run_goal_cells,
)
from swarmjax.calibration.scenes import (
                                         chain_turns,
                                         explorer_circle,
                                         recorded_scenes,
                                         scenes,
                                         straight_chain,
)
from swarmjax.calibration.variants import (
                                         SENSITIVITY_PARAMS,
                                         VARIANT_SETS,
                                         CalibrationConfig,
                                         Variant,
                                         defaults_variant,
                                         one_at_a_time,
                                         v1_variant,
                                         varied,
)

__all__ = ["CLAIMS", "MEASURES", "Claim", "cell_table", "score", "score_all", "with_measure",
           "GOAL_ROBOTS", "GOAL_SETUPS", "goal_cells", "score_goal", "score_goal_all", "cell_text",
           "goal_table", "overlap_text", "score_figure", "score_sweep", "write_goal_outputs",
           "write_outputs", "normalized", "own_folder", "read_calibration_chunks",
           "read_goal_chunks", "recorded_config", "run_calibration", "run_goal_cells",
           "chain_turns", "explorer_circle", "recorded_scenes", "scenes", "straight_chain",
           "SENSITIVITY_PARAMS", "VARIANT_SETS", "CalibrationConfig", "Variant",
           "defaults_variant", "one_at_a_time", "v1_variant", "varied"]
