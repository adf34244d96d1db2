"""The ground under the rover: flat, a uniform slope, or a heightmap (docs/scenarios.md,
``[terrain]``; docs/simulation.md, "Terrain").

A :class:`Terrain` is part of a :class:`rover.scenario.Scenario`. Its surface is
``z = height(x, y)`` in the world frame W (z up); :func:`surface` gives the height and the
unit upward normal at any points, vectorised over numpy arrays, so that the soil forces can
measure each slice's sinkage along the local normal (:func:`sinkage`).

* ``flat``: z = 0, n = (0, 0, 1).
* ``slope``: a plane through the origin rising at ``slope_deg`` towards the azimuth
  ``direction_deg`` (the uphill direction in the world plane, from +x towards +y):
  z = tan(theta) (x cos(psi) + y sin(psi)).
* ``heightmap``: a grid of heights ``H[i, j]`` at x = x0 + i spacing, y = y0 + j spacing,
  the grid centred on the world origin (x0 = -(nx - 1) spacing / 2, y0 likewise), read from
  a ``.npy`` or CSV file or generated as dunes ``amplitude sin(2 pi d / wavelength)`` with d
  the distance along ``direction_deg``. Between the nodes the height is the bicubic
  (Catmull-Rom) interpolant, continuously differentiable, so that the normal
  (-dz/dx, -dz/dy, 1) / norm is continuous; beyond the grid the edge heights continue level.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rover.params import check_range

TERRAINS = ("flat", "slope", "heightmap")
MAX_SLOPE_DEG = 45.0  #: slopes are in [0, 45) deg
MAX_GRID = 4096  #: largest grid side [nodes]
#: The keys of each kind in a scenario file (besides ``kind``).
KEYS = {"flat": (), "slope": ("slope_deg", "direction_deg"),
        "heightmap": ("spacing", "file", "wavelength", "amplitude", "direction_deg", "size")}


@dataclass(frozen=True)
class Terrain:
    """The ground surface z = height(x, y) in W.

    A heightmap is read (``file``) or generated (``wavelength`` and ``amplitude``) once, when
    the terrain is made; its grid is :attr:`heights` (not compared: two terrains of the same
    file are equal, and :meth:`physical` hashes the heights themselves).
    """

    kind: str = "flat"  # "flat", "slope" or "heightmap"
    slope_deg: float = 0.0  # slope angle [deg], in [0, 45); slope only
    direction_deg: float = 0.0  # azimuth of the uphill (slope) or of the dunes' wave vector
    #                             (heightmap) in the world plane, from +x towards +y [deg]
    spacing: float = 0.0  # grid spacing [m], in (0, 100]; heightmap only
    file: str = ""  # heights file (.npy, or CSV of rows along y); heightmap only
    wavelength: float = 0.0  # dune wavelength [m], in (0, 1000]; generated heightmap
    amplitude: float = 0.0  # dune amplitude (crest height above the mean) [m], in [0, 10]
    size: float = 20.0  # side of the generated square grid [m], in (0, 10000]
    heights: np.ndarray | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.kind not in TERRAINS:
            raise ValueError(f"Terrain.kind must be one of {', '.join(TERRAINS)}, "
                             f"got {self.kind!r}")
        set_ = object.__setattr__
        set_(self, "direction_deg", check_range("Terrain", "direction_deg",
                                                self.direction_deg, -360.0, 360.0))
        set_(self, "slope_deg", check_range("Terrain", "slope_deg", self.slope_deg, 0.0,
                                            MAX_SLOPE_DEG, hi_open=True))
        if self.kind != "heightmap":
            return
        set_(self, "spacing", check_range("Terrain", "spacing", self.spacing, 0.0, 100.0,
                                          lo_open=True))
        generated = self.wavelength != 0.0 or self.amplitude != 0.0
        if bool(self.file) == generated:
            raise ValueError("Terrain: a heightmap takes a file or dunes (wavelength and "
                             "amplitude), one of the two")
        if self.file:
            grid = read_heights(Path(self.file))
        else:
            set_(self, "wavelength", check_range("Terrain", "wavelength", self.wavelength,
                                                 0.0, 1000.0, lo_open=True))
            set_(self, "amplitude", check_range("Terrain", "amplitude", self.amplitude,
                                                0.0, 10.0))
            set_(self, "size", check_range("Terrain", "size", self.size, 0.0, 1e4,
                                           lo_open=True))
            n = int(round(self.size / self.spacing)) + 1
            if not 4 <= n <= MAX_GRID:
                raise ValueError(f"Terrain.size / Terrain.spacing must give 4 to {MAX_GRID} "
                                 f"nodes a side, got {n}")
            grid = dunes(n, self.spacing, self.wavelength, self.amplitude,
                         self.direction_deg)
        grid.setflags(write=False)
        set_(self, "heights", grid)

    def to_dict(self) -> dict:
        """The ``[terrain]`` table: ``kind`` and the keys of that kind that are set."""
        keys = KEYS[self.kind]
        if self.kind == "heightmap":
            keys = (("spacing", "file") if self.file else
                    ("spacing", "wavelength", "amplitude", "direction_deg", "size"))
        return {"kind": self.kind, **{key: getattr(self, key) for key in keys}}

    def physical(self) -> dict:
        """:meth:`to_dict` with a heightmap's file replaced by the SHA-256 of its heights,
        so that a cache key follows the ground, not the file's name."""
        out = self.to_dict()
        if self.heights is not None:
            out.pop("file", None)
            out["heights_sha256"] = hashlib.sha256(
                np.ascontiguousarray(self.heights).tobytes()
                + str(self.heights.shape).encode()).hexdigest()
        return out


def read_heights(path: Path) -> np.ndarray:
    """The grid of a heights file: ``.npy`` (a 2-D float array) or CSV (rows of numbers,
    ``#`` comments); ``H[i, j]`` at x index i, y index j [m]. ``ValueError`` naming
    ``terrain.file`` if it is missing or not a finite grid of 4 to :data:`MAX_GRID` nodes a
    side."""
    where = f"Terrain.file {str(path)!r}"
    try:
        if path.suffix == ".npy":
            grid = np.load(path, allow_pickle=False)
        elif path.suffix == ".csv":
            grid = np.loadtxt(path, delimiter=",", ndmin=2)
        else:
            raise ValueError(f"{where} must end in .npy or .csv")
    except FileNotFoundError:
        raise ValueError(f"{where}: no such file") from None
    except (OSError, ValueError) as err:
        if str(err).startswith(where):
            raise
        raise ValueError(f"{where}: cannot read a grid of heights: {err}") from None
    grid = np.asarray(grid)
    if grid.ndim != 2 or not np.issubdtype(grid.dtype, np.number) \
            or not (4 <= min(grid.shape) and max(grid.shape) <= MAX_GRID) \
            or not np.all(np.isfinite(grid)):
        raise ValueError(f"{where} must hold a 2-D grid of finite heights [m], 4 to "
                         f"{MAX_GRID} nodes a side, got shape {grid.shape}")
    return np.array(grid, dtype=float)


def dunes(n: int, spacing: float, wavelength: float, amplitude: float,
          direction_deg: float) -> np.ndarray:
    """An ``(n, n)`` grid of dunes ``amplitude sin(2 pi d / wavelength)``, d the distance
    from the origin along ``direction_deg``, on the centred grid of ``spacing`` [m]."""
    x = (np.arange(n) - 0.5 * (n - 1)) * spacing
    psi = math.radians(direction_deg)
    d = np.cos(psi) * x[:, None] + np.sin(psi) * x[None, :]
    return amplitude * np.sin(2.0 * math.pi * d / wavelength)


def _grid_surface(grid: np.ndarray, spacing: float, x: np.ndarray, y: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Height and gradient (dz/dx, dz/dy) of the bicubic interpolant of ``grid`` at the
    points (x, y) (arrays of one shape), compiled: the force system evaluates it at every
    slice at every derivative evaluation; the compiled code lives in
    :mod:`rover.bicubic`, imported here so that reading a scenario does not load numba."""
    from rover.bicubic import grid_surface

    z, gx, gy = grid_surface(np.ascontiguousarray(grid, dtype=float), float(spacing),
                                   np.ravel(x).astype(float), np.ravel(y).astype(float))
    return z.reshape(x.shape), gx.reshape(x.shape), gy.reshape(x.shape)


def surface(terrain: Terrain, x, y) -> tuple[np.ndarray, np.ndarray]:
    """Height ``z`` [m] and unit upward normal ``n`` (shape ``(..., 3)``) of the surface at
    the points (x, y) [m] in W (arrays of one shape, or numbers)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    # (written for the force system, which calls it at every derivative evaluation: numpy's
    # broadcast_to and broadcast_shapes cost more than the arithmetic here)
    shape = x.shape if x.shape == y.shape else np.broadcast_shapes(x.shape, y.shape)
    n = np.empty(shape + (3,))
    if terrain.kind == "flat":
        n[...] = (0.0, 0.0, 1.0)
        return np.zeros(shape), n
    if terrain.kind == "slope":
        t = math.tan(math.radians(terrain.slope_deg))
        psi = math.radians(terrain.direction_deg)
        gx, gy = t * math.cos(psi), t * math.sin(psi)
        z = np.zeros(shape)
        z += gx * x
        z += gy * y
        norm = math.sqrt(gx * gx + gy * gy + 1.0)
        n[...] = (-gx / norm, -gy / norm, 1.0 / norm)
        return z, n
    if x.shape != shape or y.shape != shape:
        x, y = np.broadcast_to(x, shape), np.broadcast_to(y, shape)
    z, gx, gy = _grid_surface(terrain.heights, terrain.spacing, x, y)
    n[..., 0], n[..., 1], n[..., 2] = -gx, -gy, 1.0
    n /= np.sqrt(gx * gx + gy * gy + 1.0)[..., None]
    return z, n


def height(terrain: Terrain, x, y) -> np.ndarray:
    """Surface height at (x, y) [m]."""
    return surface(terrain, x, y)[0]


def normal(terrain: Terrain, x, y) -> np.ndarray:
    """Unit upward surface normal at (x, y), shape ``(..., 3)``."""
    return surface(terrain, x, y)[1]


def sinkage(terrain: Terrain, p_WQ: np.ndarray, r: float) -> np.ndarray:
    """Sinkage of a screw of tip radius ``r`` whose axis point is ``p_WQ`` (``(..., 3)``)
    [m]: ``r - (p_WQ - p_surface) . n``, p_surface the surface point below Q and n the
    normal there (on flat ground r - z_Q)."""
    p = np.asarray(p_WQ, dtype=float)
    z, n = surface(terrain, p[..., 0], p[..., 1])
    return r - (p[..., 2] - z) * n[..., 2]


def tangent_frame(terrain: Terrain, x: float, y: float, yaw: float) -> np.ndarray:
    """Rotation matrix (3, 3) of a frame at (x, y) with z along the surface normal and x the
    tangent whose horizontal projection points along the heading ``yaw`` [rad] (the rover
    resting on the surface at that yaw)."""
    n = normal(terrain, x, y)
    c, s = math.cos(yaw), math.sin(yaw)
    ex = np.array([c, s, -(n[0] * c + n[1] * s) / n[2]])  # in the tangent plane
    ex /= np.linalg.norm(ex)
    return np.column_stack([ex, np.cross(n, ex), n])


def mesh(terrain: Terrain, centre: tuple[float, float], half_size: float, cells: int = 80
         ) -> tuple[np.ndarray, np.ndarray]:
    """A triangle mesh of the surface over the square of ``half_size`` [m] around
    ``centre``: Meshcat's ``(3, V)`` vertices and ``(3, F)`` faces (int32)."""
    s = np.linspace(-half_size, half_size, cells + 1)
    X, Y = np.meshgrid(centre[0] + s, centre[1] + s, indexing="ij")
    Z = height(terrain, X, Y)
    vertices = np.vstack([X.ravel(), Y.ravel(), Z.ravel()])
    i, j = np.meshgrid(np.arange(cells), np.arange(cells), indexing="ij")
    a = (i * (cells + 1) + j).ravel()
    b, c, d = a + cells + 1, a + 1, a + cells + 2
    faces = np.hstack([np.vstack([a, b, c]), np.vstack([c, b, d])]).astype(np.int32)
    return vertices, faces
