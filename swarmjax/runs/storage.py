"""The on-disk format of a sweep folder, and the one way files are written (atomically).

Layout of a sweep folder:
    sweep.json                 the config this folder belongs to (a rerun must match it)
    <setup_id>.parquet         one row per trial, written when the setup is complete
    .chunks/<setup_id>/*.parquet  finished chunks of a setup in progress (removed when merged)
    summary.csv                per (setup, pair) means, sds and success intervals
    report.md, figures/        the report (swarmjax.analysis.report)
Every file is written to a temporary name and renamed (``atomic_write``), so a killed run leaves
only whole files. Tables carry their metadata (config, commits, devices, timings) as JSON: in
the Parquet schema, or in a CSV's first line.
"""

import contextlib
import json
import os
import shutil
import subprocess
import tempfile
from typing import Optional

import pandas as pd

from swarmjax.runs.design import EXPERIMENTS, SweepConfig

META_KEY = b"swarmjax"


@contextlib.contextmanager
def atomic_write(path: str):
  """Yields a temporary path beside ``path``; renames it to ``path`` once the block succeeds."""
  tmp = f"{path}.tmp-{os.getpid()}"
  try:
    yield tmp
    os.replace(tmp, path)
  finally:
    if os.path.exists(tmp):
      os.remove(tmp)


def write_json(obj, path: str) -> None:
  with atomic_write(path) as tmp, open(tmp, "w") as f:
    json.dump(obj, f, indent=1)


def write_text(text: str, path: str) -> None:
  with atomic_write(path) as tmp, open(tmp, "w") as f:
    f.write(text)


def require_writable_folder(folder: str, what: str) -> None:
  """Makes ``folder`` (and its parents) and writes a probe file there; raises ValueError naming
  ``what`` and the folder when either fails (permissions, a read-only or virtual filesystem)."""
  try:
    os.makedirs(folder, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=folder, prefix=".swarmjax-probe-"):
      pass
  except OSError as error:
    raise ValueError(f"{what} {folder!r} cannot be written ({error.strerror or error}); "
                     "choose another path") from None


def check_out_dir(out_dir: str, config: SweepConfig, overwrite: bool) -> None:
  """Refuses a folder that holds another config (unless overwrite) or cannot be written."""
  if os.path.exists(out_dir) and not os.path.isdir(out_dir):
    raise ValueError(f"--out {out_dir!r} exists and is not a folder")
  require_writable_folder(out_dir, "--out")
  stored = stored_config(out_dir)
  if stored is not None and not overwrite:
    if stored != config.to_json():
      changed = sorted(k for k in set(stored) | set(config.to_json())
                       if stored.get(k) != config.to_json().get(k))
      tracked = tracked_files(out_dir)
      advice = (f"use another --out: it holds {len(tracked)} files committed to git, which "
                "--overwrite would replace" if tracked
                else "use another --out, or --overwrite to replace it")
      raise ValueError(f"{out_dir!r} holds a sweep with another config (differs in: "
                       f"{', '.join(changed)}); {advice}")


def tracked_files(folder: str) -> list:
  """The files under ``folder`` that git tracks (none outside a checkout or without git)."""
  try:
    listed = subprocess.run(["git", "ls-files", "--", "."], capture_output=True, text=True,
                            cwd=folder, check=True).stdout  # paths relative to ``folder``
  except (OSError, subprocess.CalledProcessError):
    return []
  return listed.split()


def recorded_metadata(out_dir: str) -> Optional[dict]:
  """``out_dir/sweep.json`` as the sweep wrote it (version, config, seeds), or None."""
  manifest = os.path.join(out_dir, "sweep.json")
  if not os.path.exists(manifest):
    return None
  return read_json(manifest)


def read_json(path: str):
  """A JSON file this package wrote; a file that does not parse is refused naming it."""
  try:
    with open(path) as f:
      return json.load(f)
  except ValueError as error:
    raise ValueError(f"{path} is not valid JSON ({error}): it was cut short or edited; restore "
                     "it, or remove it to start the folder anew") from None


def stored_config(out_dir: str) -> Optional[dict]:
  """The config (as JSON) recorded in ``out_dir/sweep.json``, normalized, or None."""
  recorded = recorded_metadata(out_dir)
  return None if recorded is None else normalized_config(recorded["config"])


def normalized_config(recorded: Optional[dict]) -> Optional[dict]:
  """A recorded config (JSON) with the fields added since filled in at their defaults of then,
  so that folders and tables of one design compare equal across versions. What is not a config
  of any version is returned as it is (and so compares unequal)."""
  try:
    return SweepConfig.from_json(recorded).to_json()
  except (TypeError, KeyError, ValueError, AttributeError):
    return recorded


def git_commit() -> str:
  """HEAD of the checkout, or $SWARMJAX_GIT_COMMIT where the tree travelled without .git."""
  if os.environ.get("SWARMJAX_GIT_COMMIT"):
    return os.environ["SWARMJAX_GIT_COMMIT"]
  try:
    return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                          cwd=os.path.dirname(os.path.abspath(__file__)),
                          check=True).stdout.strip()
  except (OSError, subprocess.CalledProcessError):
    return "unknown"


def metadata(config: SweepConfig, **extra) -> dict:
  from swarmjax import __version__
  return {"swarmjax_version": __version__, "config": config.to_json(),
          "seeds": list(config.seeds), **extra}


def write_parquet(frame: pd.DataFrame, path: str, meta: dict) -> None:
  """Atomically writes ``frame`` with ``meta`` (JSON) in the schema metadata."""
  import pyarrow as pa
  import pyarrow.parquet as pq
  table = pa.Table.from_pandas(frame, preserve_index=False)
  table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                         META_KEY: json.dumps(meta).encode()})
  with atomic_write(path) as tmp:
    pq.write_table(table, tmp)


def readable(path: str) -> bool:
  """Whether ``path`` is a whole Parquet file (a copy cut short or a full disk leaves others)."""
  import pyarrow.parquet as pq
  try:
    pq.read_metadata(path)
  except (OSError, ValueError):
    return False
  return True


def read_metadata(path: str) -> dict:
  import pyarrow.parquet as pq
  return json.loads(pq.read_schema(path).metadata[META_KEY])


def write_csv(frame: pd.DataFrame, path: str, meta: dict) -> None:
  """Atomically writes a CSV whose first line is ``# swarmjax <meta JSON>``."""
  with atomic_write(path) as tmp, open(tmp, "w") as f:
    f.write(f"# swarmjax {json.dumps(meta)}\n")
    frame.to_csv(f, index=False)


def read_csv_metadata(path: str) -> dict:
  """The metadata ``write_csv`` put in the first line of ``path`` (``{}`` if it has none)."""
  with open(path) as f:
    first = f.readline()
  prefix = "# swarmjax "
  if not first.startswith(prefix):
    return {}
  try:
    return json.loads(first[len(prefix):])
  except ValueError as error:
    raise ValueError(f"{path}: its first line is not the metadata this package writes "
                     f"({error}); remove it and run `swarmjax report` to rebuild it") from None


def manifest_tables(out_dir: str) -> Optional[list]:
  """The setup tables (``<setup_id>.parquet``) a sweep folder's manifest names; None without a
  readable manifest."""
  try:
    return [f"{spec.setup_id}.parquet"
            for spec in SweepConfig.from_json(stored_config(out_dir)).setups()]
  except (TypeError, KeyError, ValueError, AttributeError):
    return None


def read_trials(out_dir: str) -> pd.DataFrame:
  """All finished setup tables of a sweep folder in one frame (the tables its manifest names:
  other files there are left alone)."""
  names = manifest_tables(out_dir)
  if names is None:
    names = [p for p in os.listdir(out_dir) if p.endswith(".parquet")]
  paths = sorted(p for p in names if os.path.exists(os.path.join(out_dir, p)))
  if not paths:
    raise ValueError(f"no trial tables (*.parquet) in {out_dir!r}")
  from swarmjax.runs.schema import read_table  # here: the schema imports jax, the CLI's help not
  return pd.concat([read_table(os.path.join(out_dir, p)) for p in paths], ignore_index=True)


def clear_sweep(out_dir: str) -> None:
  """Removes what the folder's recorded sweep wrote, and nothing else: the tables of the setups
  its manifest names, the summary, the report, its figures and chunk folders, the manifest."""
  # Without a readable manifest no table can be told from a user's file: none is removed.
  tables = manifest_tables(out_dir) or []
  for name in ["summary.csv", "report.md", *tables, "sweep.json"]:
    if os.path.isfile(os.path.join(out_dir, name)):
      os.remove(os.path.join(out_dir, name))
  if os.path.isdir(os.path.join(out_dir, ".chunks")):
    shutil.rmtree(os.path.join(out_dir, ".chunks"))
  figures = os.path.join(out_dir, "figures")
  if os.path.isdir(figures):
    # The report's names: <setup_id>-<measure>.png, overview-<...>.png, <experiment>-<...>.png.
    ours = tuple(f"{t[:-len('.parquet')]}-" for t in tables) + ("overview-",) + tuple(
        f"{e}-" for e in EXPERIMENTS)
    for name in os.listdir(figures):
      if name.endswith(".png") and name.startswith(ours):
        os.remove(os.path.join(figures, name))
    if not os.listdir(figures):
      os.rmdir(figures)
