"""Writing output files whole or not at all."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO


def write_atomic(path: str | Path, write: Callable[[BinaryIO], None] | bytes | str) -> Path:
    """Write ``path`` through a temporary file in its folder, renamed when complete, so that
    a reader never sees half a file and a failed write leaves an existing file untouched.

    ``write`` is the content (bytes or UTF-8 text) or a function that writes to a binary
    file. ``OSError`` propagates, after the temporary file is removed.
    """
    path = Path(path)
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        with open(partial, "wb") as f:
            if callable(write):
                write(f)
            else:
                f.write(write.encode() if isinstance(write, str) else write)
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
    return path
