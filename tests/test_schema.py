"""The output schema: trial tables are built and checked against one list of columns, and the
docs name every column in it."""

import os
import re
import shutil

import pandas as pd
import pytest

from swarmjax.analysis.check import check_sweep
from swarmjax.runs import schema
from swarmjax.runs.storage import read_metadata, write_parquet

ROOT = os.path.join(os.path.dirname(__file__), "..")
SMOKE = os.path.join(ROOT, "results", "smoke")
TABLE = os.path.join(SMOKE, "goal_search-moving-d180.parquet")


def test_committed_tables_are_the_schema_in_order_and_dtype():
  frame = schema.read_table(TABLE)  # the smoke tables predate the failure rate: read as 0
  assert list(frame.columns) == schema.names(schema.TRIAL)
  assert schema.problems(pd.read_parquet(TABLE)) == []
  assert schema.problems(frame) == []
  assert schema.conform(frame).equals(frame)


def test_conform_refuses_a_missing_or_extra_column_and_problems_name_them():
  frame = pd.read_parquet(TABLE)
  with pytest.raises(ValueError, match="missing \\['seed'\\]"):
    schema.conform(frame.drop(columns="seed"))
  with pytest.raises(ValueError, match="extra \\['colour'\\]"):
    schema.conform(frame.assign(colour=1))
  assert schema.problems(frame.drop(columns="seed")) == ["columns missing: seed"]
  assert schema.problems(frame.drop(columns="link_breaks")) == ["columns missing: link_breaks"]
  assert schema.problems(frame.astype({"n_chains": "float64"})) == [
      "column n_chains is float64, the schema says int32"]


def test_tables_from_before_the_diagnostics_pass_without_them():
  frame = pd.read_parquet(TABLE).drop(columns=schema.names(schema.DIAGNOSTICS))
  assert schema.problems(frame) == []


def test_tables_from_before_the_chains_diagnostics_read_them_empty_as_a_group():
  older = pd.read_parquet(TABLE).drop(columns=sorted(schema.DIAGNOSTICS_ADDED))
  assert schema.problems(older) == []
  frame = schema.with_added(older)
  assert list(frame.columns) == schema.names(schema.TRIAL)
  for name in schema.DIAGNOSTICS_ADDED:
    assert frame[name].isna().all() and str(frame[name].dtype) == "float32", name
  # one of them without the others is a broken table, not an older one
  assert schema.problems(older.assign(chains_mean=1.0).astype({"chains_mean": "float32"})) == [
      "columns missing: " + ", ".join(c for c in schema.names(schema.TRIAL)
                                      if c in schema.DIAGNOSTICS_ADDED and c != "chains_mean")]
  # a table without any diagnostics gains none
  bare = pd.read_parquet(TABLE).drop(columns=schema.names(schema.DIAGNOSTICS))
  assert not set(schema.with_added(bare).columns) & schema.DIAGNOSTICS_ADDED


def test_check_reports_a_column_of_the_wrong_dtype(tmp_path):
  out = tmp_path / "sweep"
  shutil.copytree(SMOKE, out)
  path = os.path.join(out, "goal_search-moving-d180.parquet")
  meta = read_metadata(path)
  write_parquet(pd.read_parquet(path).astype({"max_distance_m": "float64"}), path, meta)
  assert any("max_distance_m is float64" in p for p in check_sweep(str(out)).problems)


def test_the_docs_name_every_column():
  text = "".join(open(os.path.join(ROOT, f)).read() for f in ("README.md", "docs/model.md"))
  for name in schema.names(schema.TRIAL):
    pattern = re.sub(r"^(final|time|changes)_.*", r"\1_<", name)
    assert f"`{name}`" in text or f"`{pattern}" in text, name
