"""Physics of the consistent traction model: the paper's Section 5.2 statements with the
Section 5.1 parameters, Mohr-Coulomb bound, symmetry, continuity, dissipation."""

from dataclasses import replace

import numpy as np
import pytest

from rover.params import (
    PAPER_INTERACTION,
    PAPER_SCREW,
    PAPER_SOIL,
    PROTOTYPE_SCREW,
)
from rover.scenario import resolve
from rover.traction import paper_traction, screw_wrench, static_sinkage, traction_curve

SLIP = np.linspace(0.0, 0.995, 200)
PROTOTYPE = resolve("prototype")  # the prototype's vehicle on the Section 5.1 soil, on Earth


FIG11 = replace(PAPER_INTERACTION, c3=0.2, c4=0.03)  # the Fig. 11 captions' nominal set


def fx_curve(screw=PAPER_SCREW, inter=FIG11, variant="consistent", slip=SLIP):
    return traction_curve(variant, screw, PAPER_SOIL, inter, slip).Fx


def random_states(n=4000, seed=0):
    rng = np.random.default_rng(seed)
    return dict(v_x=rng.normal(0, 0.03, n), v_y=rng.normal(0, 0.03, n),
                v_z=np.zeros(n), omega=rng.normal(0, 3.0, n), sinkage=rng.uniform(0, 0.04, n))


# --- Section 5.2 statements ------------------------------------------------------------------

def test_fx_rises_with_slip_over_most_of_the_range():
    """'F_x increases with an increase in s_x in most situations' (Section 5.2), over the
    Fig. 11 ranges (c3 0.2-0.8, c4 0.01-0.03 m) for eta >= 16 deg. Below that the short screw
    (b = N p) never beats its bulldozing, see docs/model.md."""
    rising = []
    for eta in (16.0, 20.0, 30.0):
        for c3 in (0.2, 0.4, 0.6, 0.8):
            for c4 in (0.01, 0.02, 0.03):
                fx = fx_curve(replace(PAPER_SCREW, eta_deg=eta), replace(FIG11, c3=c3, c4=c4))
                assert SLIP[fx.argmax()] >= 0.5, (eta, c3, c4)  # rises at least up to s = 0.5
                rising.append(np.mean(np.diff(fx) > 0))
    assert np.mean(np.array(rising) >= 0.6) >= 0.85


def test_eta_matters_little_below_half_slip_and_a_lot_at_high_slip():
    """Fig. 11(a): 'eta has little effect on F_x until s_x = 0.5 ... an increase in eta
    results in a pronounced increase in F_x under s_x >> 0.5'."""
    etas = (5.0, 10.0, 16.0, 20.0, 30.0)
    curves = np.array([fx_curve(replace(PAPER_SCREW, eta_deg=e)) for e in etas])
    spread = curves.max(axis=0) - curves.min(axis=0)
    low = spread[SLIP <= 0.3].max()
    high = spread[SLIP >= 0.9].min()
    assert low < 0.25 * high
    at_high = curves[:, SLIP >= 0.9].mean(axis=1)
    assert np.all(np.diff(at_high) > 0)  # ordered by eta at high slip
    assert at_high[-1] > 2.0 * at_high[2]  # 30 deg more than twice 16 deg


def test_c3_gives_somewhat_larger_fx_less_than_eta():
    """Fig. 11(b): larger c3 -> larger F_x, but 'c3 is unlikely to have a significant impact
    on F_x, compared to eta'."""
    c3s = (0.2, 0.4, 0.6, 0.8)
    curves = np.array([fx_curve(inter=replace(FIG11, c3=c)) for c in c3s])
    positive = SLIP >= 0.1
    assert np.all(np.diff(curves[:, positive], axis=0) > 0)
    eta_curves = np.array([fx_curve(replace(PAPER_SCREW, eta_deg=e)) for e in (5.0, 30.0)])
    high = SLIP >= 0.8
    c3_effect = (curves[-1, high] - curves[0, high]).mean()
    eta_effect = (eta_curves[1, high] - eta_curves[0, high]).mean()
    assert 0 < c3_effect < 0.5 * eta_effect


def test_fx_has_a_maximum_in_sinkage_through_c4():
    """Fig. 11(c): 'With respect to h, F_x possesses a maximum value.'"""
    c4s = np.linspace(0.0, 0.04, 17)  # h = h0 + 0.9 c4 stays below r = 0.05 m
    fx_at_high_slip = np.array([fx_curve(inter=replace(FIG11, c4=c),
                                         slip=np.array([0.9]))[0] for c in c4s])
    k = fx_at_high_slip.argmax()
    assert 0 < k < len(c4s) - 1, fx_at_high_slip  # interior maximum
    assert 0.015 <= c4s[k] <= 0.045
    # and the nominal curve (c4 = 0.03) itself peaks before full slip
    fx = fx_curve()
    assert 0.5 < SLIP[fx.argmax()] < 0.9


def test_paper_variant_as_printed_keeps_shear_at_zero_slip():
    """The printed Eq. 25-26 give j > 0 at s_x = 0 (model notes, item 4): F_x(0) > 0."""
    out = paper_traction(PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION, np.array([0.0, 0.5]))
    assert out.Fx[0] > 5.0
    assert out.sinkage == pytest.approx([0.01, 0.025])  # Eq. 27


def test_consistent_thrust_vanishes_at_zero_slip():
    w = screw_wrench(PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION, PAPER_SCREW.pitch / 4, 0, 0,
                     np.pi / 2, 0.01, excavation=False)
    assert abs(float(w.thrust)) < 1e-9
    assert float(w.slip) == pytest.approx(0.0, abs=1e-12)


# --- bounds and invariants -------------------------------------------------------------------

def test_mohr_coulomb_bound():
    """|shear resultant| <= A c + N tan(phi) (Eq. 14 integrated), for any state."""
    st = random_states()
    w = screw_wrench(PROTOTYPE_SCREW, PAPER_SOIL, replace(PAPER_INTERACTION, bulldozing=0.0),
                     **st)
    bound = w.contact_area * PAPER_SOIL.c + w.normal_load * np.tan(PAPER_SOIL.phi)
    assert np.all(np.abs(w.thrust) <= bound + 1e-9)
    assert np.any(np.abs(w.thrust) > 0.5 * bound)  # the bound is approached, not vacuous
    # with no lateral motion the normal stresses have no net lateral part, so the whole
    # horizontal force is shear and obeys the same bound
    st["v_y"][:] = 0.0
    w = screw_wrench(PROTOTYPE_SCREW, PAPER_SOIL, replace(PAPER_INTERACTION, bulldozing=0.0),
                     **st)
    bound = w.contact_area * PAPER_SOIL.c + w.normal_load * np.tan(PAPER_SOIL.phi)
    assert np.all(np.hypot(w.fx, w.fy) <= bound + 1e-9)


def test_passive_soil_is_dissipative():
    """Power of the soil wrench on the unit, F.v + M_x omega, is never positive (v_z = 0)."""
    st = random_states(seed=1)
    w = screw_wrench(PROTOTYPE_SCREW, PAPER_SOIL, PAPER_INTERACTION, **st)
    power = w.fx * st["v_x"] + w.fy * st["v_y"] + w.mx * st["omega"]
    assert np.all(power <= 1e-12)
    assert power.min() < -0.1  # and it does dissipate


def test_reversing_spin_and_velocity_reverses_thrust():
    st = random_states(500, seed=2)
    a = screw_wrench(PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION, **st)
    neg = dict(st, v_x=-st["v_x"], v_y=-st["v_y"], omega=-st["omega"])
    b = screw_wrench(PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION, **neg)
    for name in ("fx", "fy", "mx", "thrust", "my"):
        np.testing.assert_allclose(getattr(b, name), -getattr(a, name), atol=1e-9)
    np.testing.assert_allclose(b.fz, a.fz, atol=1e-9)
    # the Section 5 curve: driving backwards gives the same tractive effort
    fwd = traction_curve("consistent", PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION, SLIP)
    back = traction_curve("consistent", PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION, SLIP,
                          omega=-np.pi / 2)
    np.testing.assert_allclose(back.Fx, fwd.Fx, atol=1e-9)


def test_sinistral_and_dextral_units_are_mirror_images():
    """Reflection y -> -y maps a dextral unit onto a sinistral one: v_y and omega change sign;
    fy, mx, mz change sign; fx, fz, my do not."""
    st = random_states(500, seed=3)
    dex = screw_wrench(PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION, **st)
    mirrored = dict(st, v_y=-st["v_y"], omega=-st["omega"])
    sin = screw_wrench(PAPER_SCREW.mirrored(), PAPER_SOIL, PAPER_INTERACTION, **mirrored)
    for name, sign in (("fx", 1), ("fy", -1), ("fz", 1), ("mx", -1), ("my", 1), ("mz", -1)):
        np.testing.assert_allclose(getattr(sin, name), sign * getattr(dex, name), atol=1e-9)


def test_continuity_through_driving_braking_switch_and_rest():
    """Forces along a velocity path through v_x = v_ideal (Eq. 3's switch), v_x = 0 and
    omega = 0 are continuous: refining the path shrinks the largest jump proportionally."""
    def max_jump(n):
        t = np.linspace(-1.0, 1.0, n)
        w = screw_wrench(PROTOTYPE_SCREW, PAPER_SOIL, PAPER_INTERACTION, 0.03 * t,
                         0.004 * t, 0.0, 2.0 * t + 1.0, 0.012)
        return max(np.abs(np.diff(getattr(w, f))).max() for f in ("fx", "fy", "fz", "mx"))
    coarse, fine = max_jump(2_001), max_jump(20_001)
    assert fine < 0.2 * coarse
    assert fine < 0.5  # N, N m: no step anywhere on the path


def test_finite_at_zero_speed_and_zero_without_contact():
    w = screw_wrench(PROTOTYPE_SCREW, PAPER_SOIL, PAPER_INTERACTION, 0.0, 0.0, 0.0, 0.0, 0.01)
    assert np.isfinite([w.fx, w.fy, w.fz, w.mx, w.slip, w.slip_angle]).all()
    assert float(w.fx) == 0.0 and float(w.thrust) == 0.0 and float(w.fz) > 0.0
    for h in (0.0, -0.05):
        w = screw_wrench(PROTOTYPE_SCREW, PAPER_SOIL, PAPER_INTERACTION, 0.02, 0.01, -0.01, 3.0,
                         h)
        for name in ("fx", "fy", "fz", "mx", "my", "mz"):
            assert float(getattr(w, name)) == 0.0


def test_static_sinkage_near_h0_for_the_prototype():
    """The prototype's weight (6.4 kg over two units) sinks it by about h0 = 10 mm."""
    h = static_sinkage(PROTOTYPE_SCREW, PAPER_SOIL, PAPER_INTERACTION,
                       PROTOTYPE.weight_per_unit)
    assert h == pytest.approx(PAPER_INTERACTION.h0, rel=0.15)
    with pytest.raises(ValueError, match="load"):
        static_sinkage(PROTOTYPE_SCREW, PAPER_SOIL, PAPER_INTERACTION, -1.0)


def test_excavation_reproduces_eq27_at_nominal_load():
    """With excavation the soil bears at h - c4 s, so a unit that carries the nominal load
    while slipping sits at h_static + c4 s (Eq. 27), within the small change of the stress
    distribution with slip (theta_m of Eq. 6)."""
    inter = PAPER_INTERACTION
    load = PROTOTYPE.weight_per_unit
    h_static = static_sinkage(PROTOTYPE_SCREW, PAPER_SOIL, inter, load)
    omega = 3.0
    for s in (0.1, 0.4, 0.8):
        v_x = PROTOTYPE_SCREW.pitch * omega / (2 * np.pi) * (1 - s)
        lo, hi = 0.0, PROTOTYPE_SCREW.r
        for _ in range(50):  # vertical balance of the moving unit
            h = 0.5 * (lo + hi)
            fz = float(screw_wrench(PROTOTYPE_SCREW, PAPER_SOIL, inter, v_x, 0.0, 0.0, omega,
                                    h).fz)
            lo, hi = (h, hi) if fz < load else (lo, h)
        assert h - h_static == pytest.approx(inter.c4 * s, rel=0.1)


def test_traction_curve_rejects_sinkage_beyond_radius():
    with pytest.raises(ValueError, match="c4"):
        traction_curve("consistent", PAPER_SCREW, PAPER_SOIL,
                       replace(PAPER_INTERACTION, c4=0.06), SLIP)


def test_traction_curve_rejects_unknown_variant():
    with pytest.raises(ValueError, match="variant"):
        traction_curve("exact", PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION, SLIP)


def test_continuous_where_body_and_blade_move_in_opposite_directions():
    """Eq. 3 as printed jumps from +1 to -1 where v = -v_ideal; the model's blade slip, and so
    theta_m (Eq. 6) and the wrench, do not."""
    omega = 2.0
    v_ideal = PROTOTYPE_SCREW.pitch * omega / (2 * np.pi)
    for d in (1e-4, 1e-6):
        a, b = (screw_wrench(PROTOTYPE_SCREW, PAPER_SOIL, PAPER_INTERACTION, -v_ideal + e,
                             0.0, 0.0, omega, 0.012) for e in (-d, d))
        for name in ("fx", "fy", "fz", "mx", "blade_slip"):
            assert abs(float(getattr(a, name)) - float(getattr(b, name))) < 2e3 * d, (name, d)


# --- the Section 5 setting -------------------------------------------------------------------

def test_section_5_setting_is_the_fig11_captions_nominal_set():
    """One Section 5 setting: eta = 16 deg, c3 = 0.2, c4 = 0.03 m, the values each Fig. 11
    caption holds fixed while it varies the others; the library's constants carry it."""
    assert PAPER_SCREW.eta_deg == 16.0
    assert (PAPER_INTERACTION.c3, PAPER_INTERACTION.c4) == (0.2, 0.03)
    assert FIG11 == PAPER_INTERACTION


def test_traction_command_uses_the_library_setting(capsys):
    """``screw-rover traction`` without options is traction_curve on the library's constants."""
    import json

    from cli import main

    assert main(["traction", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    curve = traction_curve("consistent", PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION,
                           np.linspace(0.0, 1.0, 11))
    np.testing.assert_allclose(printed["Fx"], curve.Fx, rtol=1e-12)
    assert main(["traction"]) == 0
    assert "eta = 16 deg, c3 = 0.2, c4 = 0.03 m" in capsys.readouterr().out


@pytest.mark.parametrize("omega", [np.pi / 2, 0.05, -3.0])
def test_traction_curve_is_continuous_up_to_full_slip(omega):
    """At s = 1 the unit stands still; the curve takes its limit from below there (the
    regularised bulldozing would otherwise vanish: 4.7 N at 0.99, 131 N at 1.0)."""
    slip = np.linspace(0.95, 1.0, 51)
    fx = traction_curve("consistent", PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION, slip,
                        omega=omega).Fx
    steps = np.abs(np.diff(fx))
    assert steps[-1] < 1.5 * steps[:-1].max()  # the last step is like the others
    assert steps.max() < 0.2  # N per 0.001 of slip


# --- held shear (docs/model.md, "Held shear") ------------------------------------------------

def _sliding(screw, st):
    """Across- and along-blade sliding at the lowest point and their reference speeds."""
    ce, cs = np.cos(screw.eta_tip), screw.chi * np.sin(screw.eta_tip)
    w_ideal, w_body = cs * screw.r * st["omega"], ce * st["v_x"] - cs * st["v_y"]
    u_t = cs * st["v_x"] + ce * (st["v_y"] + screw.r * st["omega"])
    return w_body - w_ideal, np.maximum(abs(w_ideal), abs(w_body)), u_t


def test_held_shear_rates_vanish_above_the_knee_and_are_the_sliding_at_rest():
    """dD/dt = u (1 - |v| / rho(v)) - D |v| / d_s: exactly 0 (no held shear builds) where
    the regularised ratio is exact, above the knee 8/3 v_eps, so that steady states there
    are the model's without it; for a still screw dragged at 1 um/s, the sliding itself."""
    from rover.traction import REGULARISATION_KNEE

    knee = REGULARISATION_KNEE * PAPER_INTERACTION.v_eps
    st = random_states(4000, seed=7)
    w = screw_wrench(PROTOTYPE_SCREW, PAPER_SOIL, PAPER_INTERACTION, **st)
    _, ref_n, u_t = _sliding(PROTOTYPE_SCREW, st)
    fast_n, fast_t = ref_n >= knee, abs(u_t) >= knee
    assert fast_n.mean() > 0.5 and fast_t.mean() > 0.5
    assert np.all(w.hold_rate_n[fast_n] == 0.0) and np.all(w.hold_rate_t[fast_t] == 0.0)
    assert np.abs(w.hold_rate_n[~fast_n]).max() > 0.0  # below the knee it builds
    drag = dict(v_x=1e-6, v_y=0.0, v_z=0.0, omega=0.0, sinkage=0.01)
    w = screw_wrench(PROTOTYPE_SCREW, PAPER_SOIL, PAPER_INTERACTION, **drag)
    u_n, _, u_t = _sliding(PROTOTYPE_SCREW, drag)
    assert float(w.hold_rate_n) == pytest.approx(u_n, rel=1e-3)
    assert float(w.hold_rate_t) == pytest.approx(u_t, rel=1e-3)


def test_held_shear_resists_the_sliding_that_built_it_within_mohr_coulomb():
    """A still screw dragged along +x, +y or -x builds held shear D = u dt; the soil's
    horizontal force then opposes that drag, and for any held shear it stays within the
    strength of Eq. 14 integrated over the contact (bulldozing off)."""
    inter = replace(PAPER_INTERACTION, bulldozing=0.0)
    for v in ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.3)):
        st = dict(v_x=1e-6 * v[0], v_y=1e-6 * v[1], v_z=0.0, omega=0.0, sinkage=0.01)
        u_n, _, u_t = _sliding(PROTOTYPE_SCREW, st)
        w = screw_wrench(PROTOTYPE_SCREW, PAPER_SOIL, inter, 0.0, 0.0, 0.0, 0.0, 0.01,
                         held_n=u_n * 2e3, held_t=u_t * 2e3)  # 2 mm of drag held
        assert float(w.fx) * v[0] + float(w.fy) * v[1] < -0.5  # [N], against the drag
    rng = np.random.default_rng(8)
    st = random_states(2000, seed=9)
    w = screw_wrench(PROTOTYPE_SCREW, PAPER_SOIL, inter, **dict(st, v_y=np.zeros(2000)),
                     held_n=rng.uniform(-0.05, 0.05, 2000), held_t=rng.uniform(-0.05, 0.05, 2000))
    bound = w.contact_area * PAPER_SOIL.c + w.normal_load * np.tan(PAPER_SOIL.phi)
    assert np.all(np.hypot(w.fx, w.fy) <= bound + 1e-9)


def test_held_shear_keeps_the_units_mirror_images():
    """Under y -> -y the sliding across the blade keeps its sign and the sliding along it
    changes sign, so a sinistral unit with held shear (D_n, -D_t) is the mirror image of a
    dextral one with (D_n, D_t)."""
    rng = np.random.default_rng(10)
    st = random_states(500, seed=11)
    d_n, d_t = rng.uniform(-0.01, 0.01, 500), rng.uniform(-0.01, 0.01, 500)
    dex = screw_wrench(PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION, **st, held_n=d_n,
                       held_t=d_t)
    mirrored = dict(st, v_y=-st["v_y"], omega=-st["omega"])
    sin = screw_wrench(PAPER_SCREW.mirrored(), PAPER_SOIL, PAPER_INTERACTION, **mirrored,
                       held_n=d_n, held_t=-d_t)
    for name, sign in (("fx", 1), ("fy", -1), ("fz", 1), ("mx", -1), ("my", 1), ("mz", -1),
                       ("hold_rate_n", 1), ("hold_rate_t", -1)):
        np.testing.assert_allclose(getattr(sin, name), sign * getattr(dex, name), atol=1e-9)
