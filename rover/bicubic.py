"""The heightmap's bicubic (Catmull-Rom) interpolant, compiled: the force system evaluates
it under every slice at every derivative evaluation (docs/simulation.md, "Terrain")."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def catmull_rom(t, w, dw):
    """Weights ``w`` (4,) of the nodes i-1..i+2 at fraction t of cell i, and their
    derivatives ``dw`` in t: the Catmull-Rom cubic, C1 across nodes."""
    t2, t3 = t * t, t * t * t
    w[0], w[1] = 0.5 * (-t3 + 2 * t2 - t), 0.5 * (3 * t3 - 5 * t2 + 2)
    w[2], w[3] = 0.5 * (-3 * t3 + 4 * t2 + t), 0.5 * (t3 - t2)
    dw[0], dw[1] = 0.5 * (-3 * t2 + 4 * t - 1), 0.5 * (9 * t2 - 10 * t)
    dw[2], dw[3] = 0.5 * (-9 * t2 + 8 * t + 1), 0.5 * (3 * t2 - 2 * t)


@numba.njit(cache=True)
def grid_surface(grid, spacing, x, y):
    """Height and gradient (dz/dx, dz/dy) at the points (x, y) (n,) [m] of the bicubic
    (Catmull-Rom) interpolant of ``grid`` (nodes ``spacing`` [m] apart, centred on the
    origin); beyond the grid the edge heights continue level."""
    nx, ny = grid.shape
    z, gx, gy = np.empty(x.size), np.empty(x.size), np.empty(x.size)
    wu, dwu, wv, dwv = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    for k in range(x.size):
        u = x[k] / spacing + 0.5 * (nx - 1)
        v = y[k] / spacing + 0.5 * (ny - 1)
        inside_u = 0.0 < u < nx - 1  # beyond the grid the edge continues level
        inside_v = 0.0 < v < ny - 1
        u, v = min(max(u, 0.0), nx - 1.0), min(max(v, 0.0), ny - 1.0)
        i, j = min(int(math.floor(u)), nx - 2), min(int(math.floor(v)), ny - 2)
        catmull_rom(u - i, wu, dwu)
        catmull_rom(v - j, wv, dwv)
        h = dx = dy = 0.0
        for a in range(4):  # the 16 nodes around the point
            ia = min(max(i - 1 + a, 0), nx - 1)
            for b in range(4):
                node = grid[ia, min(max(j - 1 + b, 0), ny - 1)]
                h += wu[a] * wv[b] * node
                dx += dwu[a] * wv[b] * node
                dy += wu[a] * dwv[b] * node
        z[k] = h
        gx[k] = dx / spacing if inside_u else 0.0
        gy[k] = dy / spacing if inside_v else 0.0
    return z, gx, gy
