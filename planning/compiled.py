"""IPOPT solvers whose NLP functions are compiled C, and other C code, cached on disk.

CasADi evaluates an NLP built from ``MX`` and ``SX`` graphs in its virtual machine; compiled,
the planner solves 15-25 % faster (docs/planner.md, "Solve times"). Compiling takes 1-2 s,
so the library is kept: :func:`ipopt_solver` generates the C code of every
function IPOPT needs (the NLP and its derivatives, the code of
``Function.generate_dependencies``), and :func:`shared_library` names the library after a
hash of that code (with the code of the external functions it calls, such as the steady
map of :mod:`planning.steady`), the compiler flags and the CasADi version, and compiles it
only when the cache does not hold it yet. A change of model, grid, transcription or limits
changes the code and so the name; nothing is ever stale.

The cache folder is ``$SCREW_ROVER_CACHE``, else ``$XDG_CACHE_HOME/screw-rover``, else
``~/.cache/screw-rover``. Without ``gcc`` on the PATH, or if the library cannot be built
there, the solver runs uncompiled (with a warning in the second case).

Every cached file has a checksum beside it (``NAME.sha256``: its SHA-256, size and what it
was built from), written before the file is renamed into place. A file is used only if its
checksum matches (:func:`cache_verified`): a truncated, emptied or edited file is never read
or mapped, but removed and rebuilt, with one line on stderr. Two processes that build the
same file at once each write their own temporary file and rename it; the last rename wins.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Sequence
from functools import cache
from pathlib import Path

import casadi as cs

from rover.files import cache_dir

FLAGS = ("-O1", "-shared", "-fPIC")  # -O2 compiles 10 % longer and runs no faster here


def _checksum_file(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def cache_store(path: Path, write, built_from: str) -> Path | None:
    """Write a cache file through a temporary name with its checksum (``write`` writes to
    a binary file); None, silently, if the cache cannot be written (it only costs a
    rebuild)."""
    import json

    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(partial, "wb") as f:
            write(f)
        record = {"sha256": _sha256(partial), "size": partial.stat().st_size,
                  "built_from": built_from}
        checksum = _checksum_file(path)
        tmp = checksum.with_name(f".{checksum.name}.{os.getpid()}.partial")
        tmp.write_text(json.dumps(record))
        os.replace(tmp, checksum)
        os.replace(partial, path)
        return path
    except OSError:
        return None
    finally:
        partial.unlink(missing_ok=True)


def cache_status(path: Path) -> str:
    """``"ok"``, ``"missing"``, or why the file cannot be trusted (it is then not used)."""
    import json

    if not path.is_file():
        return "missing"
    try:
        record = json.loads(_checksum_file(path).read_text())
        size = path.stat().st_size
    except (OSError, ValueError):
        return "no checksum"
    if not isinstance(record, dict) or record.get("size") != size:
        return f"truncated or grown ({size} bytes, {record.get('size')} recorded)" \
            if isinstance(record, dict) else "bad checksum file"
    if record.get("sha256") != _sha256(path):
        return "checksum mismatch"
    return "ok"


def cache_verified(path: Path) -> bool:
    """True if ``path`` is in the cache and whole; a damaged file is removed (with its
    checksum) and reported on stderr, so that the caller rebuilds it."""
    status = cache_status(path)
    if status == "ok":
        return True
    if status != "missing":
        print(f"[planner] cache file {path.name} is damaged ({status}); rebuilding",
              file=sys.stderr, flush=True)
        for stale in (path, _checksum_file(path)):
            stale.unlink(missing_ok=True)
    return False


@cache
def keep_heap() -> bool:
    """Fix glibc's malloc thresholds so that the heap is not trimmed between factorizations.

    MUMPS allocates its workspace at every factorization of the KKT matrix and frees it
    after. With glibc's default, dynamic thresholds, the freed top of the heap went back to
    the system each time, and the next factorization faulted its pages in again: 1600-5200
    page faults per solve at N = 80, 9-13 % of the solve time (docs/planner.md, "Solve
    times"). This fixes the thresholds at the largest values glibc's own adjustment reaches,
    mmap 32 MiB and trim 64 MiB (mallopt(3)). It acts on the whole process, which then
    keeps up to 64 MiB of freed heap. Returns False, and does nothing, where the C library
    has no ``mallopt`` (not glibc).
    """
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    m_trim_threshold, m_mmap_threshold = -1, -3  # <malloc.h>
    return bool(mallopt(m_mmap_threshold, 32 << 20) and mallopt(m_trim_threshold, 64 << 20))


def shared_library(name: str, sources: Sequence[bytes]) -> Path | None:
    """The shared library built from C ``sources`` (one file each), from the disk cache.

    Named after a hash of the sources, the compiler flags and the CasADi version, and
    compiled by gcc only if the cache does not hold it yet. Returns None without gcc on the
    PATH, or (with a warning) if the library cannot be built there.
    """
    gcc = shutil.which("gcc")
    if not gcc:
        return None
    key = hashlib.sha256(b"\0".join(sources) + " ".join(FLAGS).encode()
                         + cs.__version__.encode()).hexdigest()[:16]
    folder = cache_dir()
    lib = folder / f"{name}-{key}.so"
    if cache_verified(lib):
        return lib
    with tempfile.TemporaryDirectory() as tmp:
        files = [Path(tmp, f"{name}{i}.c") for i in range(len(sources))]
        for file, source in zip(files, sources, strict=True):
            file.write_bytes(source)
        built = Path(tmp, lib.name)
        print(f"[planner] compiling {name} into {folder} (once)", file=sys.stderr, flush=True)
        try:
            subprocess.run([gcc, *FLAGS, *map(str, files), "-o", str(built)], check=True,
                           capture_output=True)
        except (OSError, subprocess.CalledProcessError) as err:
            warnings.warn(f"{name} runs uncompiled: could not build {lib}: {err}",
                          RuntimeWarning, stacklevel=3)
            return None
        stored = cache_store(lib, lambda f: f.write(built.read_bytes()),
                             f"{name}: sources {key}, gcc {' '.join(FLAGS)}, "
                             f"CasADi {cs.__version__}")
    if stored is None:
        warnings.warn(f"{name} runs uncompiled: could not write {lib}", RuntimeWarning,
                      stacklevel=3)
    return lib


def compiled_solver(name: str, plugin: str, nlp: dict, options: dict, *,
                    compile: bool | None = None, sources: Sequence[bytes] = ()):
    """``casadi.nlpsol(name, plugin, nlp, options)``, with its functions compiled.

    Parameters
    ----------
    name : str
        Solver name, a C identifier.
    plugin : str
        The nlpsol plugin: ``"ipopt"`` or ``"fatrop"``.
    nlp : dict
        ``{"x", "f", "g", "p"}`` as for ``casadi.nlpsol``.
    options : dict
        nlpsol options.
    compile : bool, optional
        Compile (default: when gcc is on the PATH).
    sources : sequence of bytes
        The C code of the external functions the NLP calls, compiled with it.
    """
    keep_heap()
    solver = cs.nlpsol(name, plugin, nlp, options)
    if compile is False or not shutil.which("gcc"):
        return solver
    with tempfile.TemporaryDirectory() as tmp:
        # What solver.generate_dependencies writes (the same bytes), but into tmp: that
        # method takes a bare file name and writes to the working directory.
        code = cs.CodeGenerator(f"{name}.c")
        code.add(solver.oracle())
        for dependency in solver.get_function():
            code.add(solver.get_function(dependency))
        code.generate(f"{tmp}{os.sep}")
        source = Path(tmp, f"{name}.c").read_bytes()
    lib = shared_library(name, [source, *sources])
    return solver if lib is None else cs.nlpsol(name, plugin, str(lib), options)


def ipopt_solver(name: str, nlp: dict, options: dict, *, compile: bool | None = None,
                 sources: Sequence[bytes] = ()):
    """:func:`compiled_solver` with IPOPT."""
    return compiled_solver(name, "ipopt", nlp, options, compile=compile, sources=sources)
