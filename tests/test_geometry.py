"""Closed forms of the paper against hand values (Eq. 1, 11, 12, 20, 21, 28-29)."""

import math

import numpy as np
import pytest

from rover.geometry import (
    contact_angles,
    ellipse_radius,
    entry_angle,
    pitch,
    shearing_distance,
    shearing_distance_of,
    shearing_factor,
    tangent_inclination,
)
from rover.params import PAPER_INTERACTION, PAPER_SCREW, PROTOTYPE_SCREW


def test_pitch_eq1_hand_value():
    # p = pi (0.05 + 0.035) tan 16 deg = 0.076571 m; b = 4 p (Section 5.1)
    assert pitch(0.05, 0.035, math.radians(16)) == pytest.approx(0.0765712, rel=1e-6)
    assert PAPER_SCREW.length == pytest.approx(4 * 0.0765712, rel=1e-6)
    # prototype, Section 2.2: r1 = 27.5 mm, r2 = 12.5 mm -> p = pi 0.0675 tan 16 deg
    assert PROTOTYPE_SCREW.pitch == pytest.approx(math.pi * 0.0675 * math.tan(math.radians(16)))


def test_entry_angle_eq11_fig6_value():
    # Section 3.4.1: h / r ~ 0.29 at theta_f = 45 deg
    h_over_r = 1 - math.cos(math.radians(45))
    assert h_over_r == pytest.approx(0.29, abs=0.005)
    assert math.degrees(entry_angle(h_over_r, 1.0)) == pytest.approx(45.0, abs=1e-9)
    assert entry_angle(0.0, 0.05) == 0.0
    assert entry_angle(-0.01, 0.05) == 0.0  # airborne: no contact
    assert entry_angle(0.05, 0.05) == pytest.approx(math.pi / 2)


def test_contact_angles_eq6_eq12():
    theta_f, theta_m, theta_r = contact_angles(0.02, 0.05, PAPER_INTERACTION, 0.5)
    assert theta_f == pytest.approx(math.acos(1 - 0.4))
    assert theta_m == pytest.approx((0.4 + 0.15 * 0.5) * theta_f)  # Eq. 6, c1 = .4, c2 = .15
    assert theta_r == pytest.approx(-PAPER_INTERACTION.c3 * theta_f)  # Eq. 12


def test_tangent_inclination_eq20():
    eta = math.radians(16)
    assert tangent_inclination(math.radians(45), eta) == pytest.approx(math.atan(math.sin(eta)))
    theta = np.linspace(-1.4, 1.4, 9)
    # eta = 90 deg: the ellipse is the circle and xi = theta
    np.testing.assert_allclose(tangent_inclination(theta, math.pi / 2), theta, atol=1e-12)
    # xi < theta for eta < 90 deg: the elliptic surface is flatter (Fig. 9)
    assert np.all(np.abs(tangent_inclination(theta, eta)) <= np.abs(theta) + 1e-15)


def test_ellipse_radius_eq21():
    eta = math.radians(16)
    assert ellipse_radius(0.0, 0.05, eta) == pytest.approx(0.05)
    # at theta = 90 deg, R = r sec(gamma) = r / sin(eta)
    assert ellipse_radius(math.pi / 2, 0.05, eta) == pytest.approx(0.05 / math.sin(eta))


def test_shearing_distance_eq28_29_switch_at_45deg():
    r, r1 = 0.05, 0.035
    assert shearing_factor(r, r1, math.radians(44.9)) < 0 < shearing_factor(r, r1,
                                                                            math.radians(45.1))
    assert abs(shearing_factor(r, r1, math.radians(45.0))) < 1e-12
    eta = math.radians(16)
    expected = math.pi * (r + r1) * math.tan(eta) / (2 * math.cos(eta))  # f_s < 0 branch
    assert shearing_distance(PAPER_SCREW) == pytest.approx(expected)
    assert expected == pytest.approx(0.039828, rel=1e-4)
    eta60 = math.radians(60)
    assert shearing_distance_of(r, r1, eta60) == pytest.approx(
        math.pi * (r + r1) * math.tan(eta60) / (2 * math.sin(eta60)))
    # both branches meet at 45 deg, so d_s is continuous there (Fig. 8(b))
    lo, hi = shearing_distance_of(r, r1, np.radians([45 - 1e-9, 45 + 1e-9]))
    assert lo == pytest.approx(hi, rel=1e-6)
