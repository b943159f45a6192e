"""The goal-search setups a calibration runs beside its chain-formation design: those the
thesis reports (G1-G5), 10 robots, on the calibration's probability grid."""

from swarmjax.calibration.goal_claims import BEST_CELLS

GOAL_SETUPS = tuple(dict.fromkeys((strategy, label) for _, strategy, label, *_ in BEST_CELLS))
GOAL_ROBOTS = 10
