"""Writing output files whole or not at all."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

_PARTIAL: set[Path] = set()  # temporary files being written now, in this process


def write_atomic(path: str | Path, write: Callable[[BinaryIO], None] | bytes | str) -> Path:
    """Write ``path`` through a temporary file in its folder, renamed when complete, so that
    a reader never sees half a file and a failed write leaves an existing file untouched.

    ``write`` is the content (bytes or UTF-8 text) or a function that writes to a binary
    file. ``OSError`` propagates, after the temporary file is removed.
    """
    path = Path(path)
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    _PARTIAL.add(partial)
    try:
        with open(partial, "wb") as f:
            if callable(write):
                write(f)
            else:
                f.write(write.encode() if isinstance(write, str) else write)
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
        _PARTIAL.discard(partial)
    return path


def exit_now(status: int) -> None:
    """Remove the files being written and leave the process at once (``os._exit``): what a
    worker does on SIGTERM, where raising may land in a C callback and be ignored."""
    for partial in list(_PARTIAL):
        partial.unlink(missing_ok=True)
    os._exit(status)


def write_table(path: str | Path, columns: dict) -> Path:
    """Equal-length columns ``{name: array}`` as ``.npz`` (one array each) or ``.csv`` (a
    header row, then one row a sample), written whole (:func:`write_atomic`)."""
    import io

    import numpy as np

    path = Path(path)
    data = {k: np.asarray(v, dtype=float) for k, v in columns.items()}
    if path.suffix == ".npz":
        buffer = io.BytesIO()
        np.savez(buffer, **data)
        return write_atomic(path, buffer.getvalue())
    if path.suffix == ".csv":
        table = np.column_stack(list(data.values()))
        buffer = io.StringIO()
        np.savetxt(buffer, table, delimiter=",", header=",".join(data), comments="",
                   fmt="%.9g")
        return write_atomic(path, buffer.getvalue())
    raise ValueError(f"a table must be .npz or .csv, got {str(path)!r}")
