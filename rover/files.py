"""Writing output files whole or not at all."""

from __future__ import annotations

import hashlib
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

_PARTIAL: set[Path] = set()  # temporary files being written now, in this process


def cache_dir() -> Path:
    """The project's disk cache: ``SCREW_ROVER_CACHE``, else ``$XDG_CACHE_HOME/screw-rover``
    (``~/.cache/screw-rover``). Not created here."""
    env = os.environ.get("SCREW_ROVER_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "screw-rover"


def kernel_code(root: Path) -> str:
    """Hash of the code of the modules with numba kernels under the source tree ``root``:
    rover/*.py and systems/forces.py [16 hex digits]."""
    digest = hashlib.sha256()
    for path in sorted((root / "rover").glob("*.py")) + [root / "systems" / "forces.py"]:
        if path.is_file():
            digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def use_kernel_cache() -> Path:
    """Cache the numba kernels in ``cache_dir()/numba/<hash of their code>``, unless
    ``NUMBA_CACHE_DIR`` is set already (then that folder, as numba would).

    Numba keys a cached kernel on its own source file only, so a kernel that calls another
    module's (the Drake force system's ``_evaluate`` calls ``rover.traction.wrench_kernel``)
    would go on loading the callee as it was compiled before an edit of that module. Named
    after the code of every module with kernels (rover/*.py and systems/forces.py), the
    folder changes with any edit, and the kernels are compiled afresh. Sets the variable
    for this process and its children, and numba's setting if numba is imported already
    (it applies to the kernels compiled after).
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    folder = cache_dir() / "numba" / kernel_code(Path(__file__).resolve().parent.parent)
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    if "numba" in sys.modules:
        sys.modules["numba"].config.CACHE_DIR = str(folder)
    return folder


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
