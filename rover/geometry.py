"""Closed-form geometry of the screw and its contact (paper Eq. 1, 6, 11, 12, 17-21, 28-29).

Pure functions over numpy arrays; angles in radians unless the name says otherwise.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from rover.params import Interaction, Screw


def pitch(r: float, r1: float, eta) -> np.ndarray:
    """Screw pitch p = pi (r + r1) tan(eta) [m], Eq. 1 (eta at the mid-blade radius)."""
    return np.pi * (r + r1) * np.tan(eta)


@numba.vectorize(["float64(float64, float64)"], cache=True)
def entry_angle(h, r):
    """Entry angle theta_f = arccos(1 - h / r) [rad], Eq. 11; 0 when h <= 0 (no contact).
    A ufunc: arrays broadcast, and the traction kernel calls it on scalars."""
    return math.acos(min(max(1.0 - h / r, -1.0), 1.0))


def contact_angles(h, r: float, inter: Interaction, slip):
    """Entry, peak-stress and effective exit angles (theta_f, theta_m, theta_r') [rad].

    theta_f from Eq. 11, theta_m = (c1 + c2 s) theta_f (Eq. 6), theta_r' = -c3 theta_f (Eq. 12).
    """
    theta_f = entry_angle(h, r)
    return theta_f, (inter.c1 + inter.c2 * np.asarray(slip)) * theta_f, -inter.c3 * theta_f


def ellipse_radius(theta, r: float, eta) -> np.ndarray:
    """Distance R(theta) of the shearing ellipse from its centre [m], Eq. 21.

    R = r sqrt(cos^2 theta + sin^2 theta sec^2 gamma), gamma = pi/2 - eta.
    """
    gamma = np.pi / 2 - np.asarray(eta)
    return r * np.sqrt(np.cos(theta) ** 2 + np.sin(theta) ** 2 / np.cos(gamma) ** 2)


def tangent_inclination(theta, eta) -> np.ndarray:
    """Inclination xi of the shearing ellipse's tangent [rad], Eq. 20.

    xi = arctan(cos(gamma) tan(theta)) with gamma = pi/2 - eta, i.e. cos(gamma) = sin(eta).
    Written with arctan2 so that it is continuous through theta = +-pi/2.
    """
    return np.arctan2(np.sin(eta) * np.sin(theta), np.cos(theta))


def shearing_factor(r: float, r1: float, eta) -> np.ndarray:
    """Effective-shearing factor f_s [-], Eq. 28; f_s >= 0 exactly when eta >= 45 deg."""
    p = pitch(r, r1, eta)
    return p / r1 - np.pi * (r + r1) * (np.tan(eta) + 1.0 / np.tan(eta)) / (2.0 * r1)


def shearing_distance_of(r: float, r1: float, eta) -> np.ndarray:
    """Effective shearing distance d_s [m], Eq. 29."""
    eta = np.asarray(eta, dtype=float)
    half = np.pi * (r + r1) * np.tan(eta) / 2.0
    return np.where(shearing_factor(r, r1, eta) >= 0.0, half / np.sin(eta), half / np.cos(eta))


def shearing_distance(screw: Screw) -> float:
    """Effective shearing distance d_s of a screw [m], Eq. 29, divided by its number of
    starts: Eq. 29 is the distance across a blade to the next one, and k blades of the same
    lead p stand p / k apart (docs/model.md, "Multi-start screws")."""
    return float(shearing_distance_of(screw.r, screw.r1, screw.eta)) / screw.starts
