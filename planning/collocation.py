"""Direct-collocation transcriptions, independent of the problem they transcribe.

A transcription turns ``dx/dt = f(x, u)`` on a uniform grid of N intervals of length h into
algebraic defect constraints and a quadrature for running costs. It works on whole
trajectories, so the same code serves CasADi symbols (the NLP) and numpy arrays (re-checks):

* ``X`` is (nx, N + 1), the states at the knots; ``U`` is (nu, N + 1), the controls there;
* Hermite-Simpson also has the interval midpoints ``Xm`` (nx, N) and ``Um`` (nu, N);
* ``F`` (nx, N + 1) and ``Fm`` (nx, N) are the state derivatives f(x, u) there, computed
  by the caller (so that the caller can share them with path constraints).

Formulas (Betts, *Practical Methods for Optimal Control*, 2nd ed., 2010, Sections 4.5-4.6;
Kelly, "An introduction to trajectory optimization", SIAM Review 59(4), 2017, Eq. 3.5, 4.4):

* trapezoidal: ``x_{k+1} - x_k - h/2 (f_k + f_{k+1}) = 0``, controls linear between knots;
  running cost ``h/2 sum(l_k + l_{k+1})``.
* Hermite-Simpson, separated form: ``x_m - (x_k + x_{k+1})/2 - h/8 (f_k - f_{k+1}) = 0`` and
  ``x_{k+1} - x_k - h/6 (f_k + 4 f_m + f_{k+1}) = 0``, controls quadratic through the knots
  and the midpoint; running cost by Simpson's rule ``h/6 sum(l_k + 4 l_m + l_{k+1})``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Trapezoidal:
    """Trapezoidal collocation (second order)."""

    name: str = "trapezoidal"
    has_midpoints: bool = False

    def defects(self, X, F, h, Xm=None, Fm=None) -> list:
        """Defect blocks, each (nx, N); zero on a trajectory of the discretised dynamics."""
        return [X[:, 1:] - X[:, :-1] - 0.5 * h * (F[:, 1:] + F[:, :-1])]

    def integral(self, lk, h, lm=None):
        """Quadrature of a running cost given at the knots ``lk`` (1, N + 1)."""
        return 0.5 * h * (_sum(lk[:, 1:]) + _sum(lk[:, :-1]))

    def control(self, t_knots: np.ndarray, U: np.ndarray, t: np.ndarray,
                Um: np.ndarray | None = None) -> np.ndarray:
        """Controls (nu, len(t)) at the times ``t``: linear between knots."""
        return np.stack([np.interp(t, t_knots, row) for row in U])


@dataclass(frozen=True)
class HermiteSimpson:
    """Hermite-Simpson collocation, separated form (fourth order)."""

    name: str = "hermite-simpson"
    has_midpoints: bool = True

    def defects(self, X, F, h, Xm=None, Fm=None) -> list:
        """Interpolation and Simpson defect blocks, each (nx, N)."""
        interpolation = Xm - 0.5 * (X[:, :-1] + X[:, 1:]) - h / 8.0 * (F[:, :-1] - F[:, 1:])
        simpson = X[:, 1:] - X[:, :-1] - h / 6.0 * (F[:, :-1] + 4.0 * Fm + F[:, 1:])
        return [interpolation, simpson]

    def integral(self, lk, h, lm=None):
        """Simpson quadrature of a running cost at the knots (1, N + 1) and midpoints (1, N)."""
        return h / 6.0 * (_sum(lk[:, 1:]) + _sum(lk[:, :-1]) + 4.0 * _sum(lm))

    def control(self, t_knots: np.ndarray, U: np.ndarray, t: np.ndarray,
                Um: np.ndarray | None = None) -> np.ndarray:
        """Controls (nu, len(t)): the quadratic through knot, midpoint and knot per interval."""
        h = t_knots[1] - t_knots[0]
        k = np.clip(np.floor((t - t_knots[0]) / h).astype(int), 0, len(t_knots) - 2)
        s = (t - t_knots[k]) / h  # position in the interval, [0, 1]
        u0, um, u1 = U[:, k], Um[:, k], U[:, k + 1]
        return (2 * (s - 0.5) * (s - 1) * u0 - 4 * s * (s - 1) * um
                + 2 * s * (s - 0.5) * u1)


TRANSCRIPTIONS = {t.name: t for t in (Trapezoidal(), HermiteSimpson())}


def transcription(name: str) -> Trapezoidal | HermiteSimpson:
    """The transcription called ``name``; ``ValueError`` listing the names otherwise."""
    try:
        return TRANSCRIPTIONS[name]
    except KeyError:
        raise ValueError(f"transcription must be one of {', '.join(TRANSCRIPTIONS)}, "
                         f"got {name!r}") from None


def _sum(a):
    """Sum of all entries, numpy or CasADi."""
    if isinstance(a, np.ndarray):
        return a.sum()
    import casadi as cs
    return cs.sum2(cs.sum1(a))
