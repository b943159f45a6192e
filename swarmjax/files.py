"""Where results go: a destination is tried for writing before any compute."""

import os
import tempfile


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
