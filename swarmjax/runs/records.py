"""The one reader of recorded configs: a manifest's JSON back into ``Params``, ``Physics`` and
``Model``, as the code that wrote it ran.

A field added to ``Physics``, ``Model`` or ``Params`` after a record was written is absent from
it. Where the behaviour before the field existed is not the field's default, the record reads
with the value the older code used (the tables below), so an old folder resumes, rescores and
compares as it ran rather than with today's defaults.
"""

import dataclasses
import json

from swarmjax.sim.model import Model
from swarmjax.sim.params import THESIS_LARGEST_GROUP, Params
from swarmjax.sim.physics import Physics

# Model fields whose default differs from what the code did before the field existed.
MODEL_BEFORE_ITS_FIELD = {"joiner_motion": "away"}
# Params fields likewise, for a record of groups where the field changes what runs: placement
# kept r_init at every size before r_init_rule, and both rules place up to
# THESIS_LARGEST_GROUP robots alike (params_from_json).
PARAMS_BEFORE_ITS_FIELD = {"r_init_rule": "fixed"}
# Physics fields likewise.
PHYSICS_BEFORE_ITS_FIELD = {"matmul_precision": "default", "mass_matrix": "recomputed",
                            "transmission": "mjx", "contact_margin": 0.0, "constraint": "mjx",
                            "camera": "xla"}



def as_recorded(kind, recorded: dict) -> dict:
  """Every field of ``kind`` (``Model`` or ``Physics``) for a record that may predate some: a
  field it lacks takes the value the code that wrote it used (``MODEL_BEFORE_ITS_FIELD``,
  ``PHYSICS_BEFORE_ITS_FIELD``, else the default)."""
  before = {Model: MODEL_BEFORE_ITS_FIELD, Physics: PHYSICS_BEFORE_ITS_FIELD}[kind]
  return {**dataclasses.asdict(kind()), **before, **recorded}


def _tuples(d: dict) -> dict:
  return {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}


def physics_from_json(recorded: dict, robots=()) -> Physics:
  """``Physics`` of a record of groups of ``robots`` (``as_recorded``). The contact rows followed
  no rule before ``contact_rows_rule``: a record that lacks it reads as "fixed" where some group
  is large enough for the rule to change its rows (more than twice its ``max_contacts``), and
  with the default elsewhere, where both give the same runs."""
  recorded = _tuples(recorded)
  rows = recorded.get("max_contacts", Physics().max_contacts)
  large = rows > 0 and max(robots, default=0) > 2 * rows
  before = {"contact_rows_rule": "fixed"} if large else {}
  return Physics(**as_recorded(Physics, {**before, **recorded}))


def model_from_json(recorded: dict) -> Model:
  return Model(**as_recorded(Model, recorded))


def params_from_json(recorded: dict, robots=()) -> Params:
  """``Params`` of a record of groups of ``robots``: a field it lacks takes the value the code
  that wrote it used (``PARAMS_BEFORE_ITS_FIELD``) where some group is larger than
  THESIS_LARGEST_GROUP, and the default elsewhere, where the two give the same runs (so a
  record of the thesis's sizes compares equal to today's config)."""
  large = max(robots, default=0) > THESIS_LARGEST_GROUP
  return Params(**{**(PARAMS_BEFORE_ITS_FIELD if large else {}), **recorded})


def to_json(obj) -> dict:
  """A frozen config record as JSON (tuples as lists, as it reads back)."""
  if dataclasses.is_dataclass(obj):
    obj = dataclasses.asdict(obj)
  return json.loads(json.dumps(obj))
