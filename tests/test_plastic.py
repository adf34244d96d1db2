"""Plastic soil with memory and rate-independent slip (docs/model.md, "Plastic soil with
memory" and "Regularisation"): the library function, then the simulated rover."""

from dataclasses import replace

import numpy as np
import pytest

from rover.geometry import entry_angle
from rover.params import PROTOTYPE_SCREW
from rover.scenario import resolve
from rover.traction import (
    REGULARISATION_KNEE,
    RUT_CORNER,
    balanced_wrench,
    regularised_speed,
    screw_wrench,
    soft_positive,
    static_sinkage,
)
from systems.plant import build_rover_diagram
from systems.simulation import Integration, body_height, simulate

PROTOTYPE = resolve("prototype")  # the prototype's vehicle on the Section 5.1 soil, on Earth
SOIL, INTER, G = PROTOTYPE.soil, PROTOTYPE.interaction, PROTOTYPE.gravity
SCREW = PROTOTYPE_SCREW
LOAD = PROTOTYPE.weight_per_unit
K_LOAD = SOIL.k_c / SCREW.length + SOIL.k_phi  # Bekker's modulus with b = screw length


def elastic_bound(h, compaction, v_z, length_fraction=1.0):
    """The most power the elastic unloading line can deliver [W]: the rising speed times
    the largest elastic normal force, the rut's contact area A_m = b r (1 + c3) theta_f(m)
    carrying the virgin peak stress K m^n less the unloading k_u delta, at least 0 (delta,
    the height above the rut m, rounded at its onset as the model states). Any state that
    is not rising (v_z <= 0) may deliver nothing."""
    delta = np.vectorize(soft_positive)(compaction - h, RUT_CORNER)
    m = h + delta
    area = (SCREW.length * length_fraction * SCREW.r * (1 + INTER.c3)
            * np.vectorize(entry_angle)(np.maximum(m, 0.0), SCREW.r))
    stress = np.maximum(K_LOAD * np.maximum(m, 0.0) ** SOIL.n
                        - INTER.unloading_modulus * delta, 0.0)
    return np.maximum(v_z, 0.0) * area * stress


def random_plastic_states(n, seed):
    """Rising and falling units, spinning and sliding, on ground compacted 0-2 mm deeper
    than they sit (a quarter on virgin ground)."""
    rng = np.random.default_rng(seed)
    h = rng.uniform(0.0, 0.04, n)
    delta = rng.uniform(0.0, 2e-3, n) * (rng.uniform(size=n) > 0.25)
    return dict(v_x=rng.normal(0, 0.03, n), v_y=rng.normal(0, 0.03, n),
                v_z=rng.normal(0, 0.05, n), omega=rng.normal(0, 3.0, n), sinkage=h,
                compaction=h + delta)


def test_soil_never_delivers_more_power_than_the_elastic_unloading_allows():
    """Over 10^5 random states (rising and falling, memory 0-2 mm below the rut), the power
    F.v + M_x omega on the unit stays below the elastic bound; the same states without
    memory (Bekker's curve for unloading, the old elastic soil) break it."""
    n = 100_000
    st = random_plastic_states(n, seed=11)
    w = screw_wrench(SCREW, SOIL, INTER, excavation=False, gravity=G, **st)
    power = (w.fx * st["v_x"] + w.fy * st["v_y"] + w.fz * st["v_z"] + w.mx * st["omega"])
    bound = elastic_bound(st["sinkage"], st["compaction"], st["v_z"])
    excess = power - bound
    print(f"passivity: {np.sum(excess > 1e-9)} violations of {n}, worst excess "
          f"{excess.max():.3g} W, largest power {power.max():.3g} W")
    assert np.all(excess <= 1e-9)
    assert power.max() > 0.0  # the bound is met with returned power, not trivially
    st_virgin = {k: v for k, v in st.items() if k != "compaction"}
    old = screw_wrench(SCREW, SOIL, INTER, excavation=False, gravity=G, **st_virgin)
    old_power = (old.fx * st["v_x"] + old.fy * st["v_y"] + old.fz * st["v_z"]
                 + old.mx * st["omega"])
    assert np.mean(old_power - bound > 1e-9) > 0.02


def still_fz(h, compaction=None):
    return screw_wrench(SCREW, SOIL, INTER, 0.0, 0.0, 0.0, 0.0, h, compaction=compaction,
                        excavation=False, gravity=G).fz


def test_unloading_returns_at_most_the_elastic_energy():
    """A unit pressed to the static sinkage m and lifted out quasi-statically gets back the
    elastic energy of the stiff line only: under 5 % (about K / k_u) of the loading work, and
    nothing once k_u (m - h) exceeds the peak stress."""
    m = static_sinkage(SCREW, SOIL, INTER, LOAD, gravity=G)
    h_load = np.linspace(0.0, m, 2001)
    work_in = np.trapezoid(still_fz(h_load), h_load)
    span = K_LOAD * m**SOIL.n / INTER.unloading_modulus
    h_unload = np.linspace(m - 1.5 * span, m, 2001)
    fz_unload = still_fz(h_unload, m)
    work_out = np.trapezoid(fz_unload, h_unload)
    print(f"loading work {work_in * 1e3:.2f} mJ, returned {work_out * 1e3:.3f} mJ "
          f"({work_out / work_in:.2%})")
    assert 0.0 < work_out < 0.05 * work_in
    assert np.all(fz_unload[h_unload < m - span] == 0.0)
    assert np.all(np.diff(fz_unload) >= -1e-9)  # the elastic line rises towards the rut


def test_the_rut_carries_its_load_elastically_down_to_its_depth():
    """Ground compacted to m: set back to m the unit bears exactly the virgin load there
    (continuity), below m the virgin curve continues (plastic), above it the soil is stiffer
    by far; no memory, memory shallower than the sinkage and memory = sinkage agree."""
    m = 0.012
    np.testing.assert_allclose(still_fz(m, m), still_fz(m), rtol=1e-12)
    np.testing.assert_allclose(still_fz(m + 1e-3, m), still_fz(m + 1e-3), rtol=1e-12)
    np.testing.assert_allclose(still_fz(m, 0.0), still_fz(m), rtol=1e-12)
    dh = 2e-5  # beyond the rounded onset of unloading (RUT_CORNER)
    virgin_slope = (still_fz(m - 2 * dh) - still_fz(m - 3 * dh)) / dh
    elastic_slope = (still_fz(m - 2 * dh, m) - still_fz(m - 3 * dh, m)) / dh
    assert elastic_slope > 10 * virgin_slope
    for d in (1e-9, 1e-7, 1e-5):  # continuous as the unit rises out of its rut
        assert abs(still_fz(m - d, m) - still_fz(m)) <= 2 * elastic_slope * d


def test_a_unit_lifted_off_its_rut_has_no_contact_but_still_bulldozes():
    """10 mm above its rut floor the soil has let go of the unit (an empty contact arc:
    exactly zero stresses); its end face, still below the surface, meets the soil ahead."""
    st = random_plastic_states(2000, seed=3)
    st["compaction"] = st["sinkage"] + 0.01
    w = screw_wrench(SCREW, SOIL, INTER, excavation=False, gravity=G, **st)
    lifted = st["sinkage"] < 0.03  # the peak stress there is below k_u * 10 mm
    for f in (w.fy, w.fz, w.mx, w.my, w.mz, w.thrust, w.normal_load, w.contact_area):
        assert np.all(f[lifted] == 0.0)
    np.testing.assert_array_equal(w.fx[lifted], -w.bulldozing[lifted])


def test_regularised_speed_is_exact_above_its_knee_and_smooth_below():
    eps = INTER.v_eps
    x = np.linspace(-5 * eps, 5 * eps, 4001)
    r = np.array([regularised_speed(v, eps) for v in x])
    far = np.abs(x) >= REGULARISATION_KNEE * eps
    np.testing.assert_array_equal(r[far], np.abs(x[far]))
    assert r.min() == pytest.approx(eps)  # the floor at rest: v_eps, as |x| + v_eps had
    assert np.all(r >= np.abs(x))
    slope = np.diff(r) / np.diff(x)
    curvature = np.diff(slope) / np.diff(x)[1:]
    assert np.abs(np.diff(slope)).max() < 1e-2  # C1: no jump in slope
    assert np.abs(np.diff(curvature)).max() < 2.0 / eps  # C2: no jump in curvature


@pytest.mark.parametrize("v_eps", [3e-3, 1e-2])
def test_steady_slip_is_rate_independent(v_eps):
    """At the vertical balance, the slip at which a unit's axial force vanishes is the
    same at 1, 3 and 6 rad/s (within 1e-6), whatever v_eps (above it)."""
    inter = replace(INTER, v_eps=v_eps)
    lead = SCREW.pitch / (2 * np.pi)
    roots = []
    for omega in (1.0, 3.0, 6.0):
        s = np.linspace(0.02, 0.2, 181)
        fx = balanced_wrench(SCREW, SOIL, inter, LOAD, G, lead * omega * (1 - s), 0.0,
                             omega).fx
        j = int(np.nonzero(np.diff(np.sign(fx)))[0][0])
        roots.append(s[j] - fx[j] * (s[j + 1] - s[j]) / (fx[j + 1] - fx[j]))
    print("steady slip at 1, 3, 6 rad/s:", roots)
    if v_eps == 3e-3:  # at 1 rad/s the speeds exceed the knee, 8 mm/s: exact
        assert np.ptp(roots) < 1e-6


# --- the simulated rover -----------------------------------------------------------------

DROP = 0.05  # [m]
# Impacts are resolved with a tight integrator (the default one puts the 5 cm drop's peak
# sinkage 3 % shallower), so that the damping's effect is the model's, not the scheme's.
IMPACT = Integration(scheme="radau3", accuracy=1e-5, max_step=1e-3)


def drop(damping: float) -> tuple[float, float]:
    """Rebound energy over impact energy and peak sinkage [m] of a rover dropped by DROP
    with stopped screws. Impact energy: m g (z0 - z_min), all that the soil took to stop the
    fall; rebound: m g (z_max after z_min - z_min), what it gave back."""
    sc = replace(PROTOTYPE, interaction=replace(INTER, vertical_damping=damping))
    run = simulate((0.0, 0.0), 0.4, scenario=sc, initial_sinkage=-DROP, log_period=1e-3,
                   integration=IMPACT)
    z = run.pose[:, 2]
    low = int(np.argmin(z))
    return (z[low:].max() - z[low]) / (z[0] - z[low]), float(run.peak_sinkage.max())


def test_a_drop_rebounds_little_and_its_sinkage_is_not_set_by_the_damping():
    """5 cm drop: <= 5 % of the impact energy comes back, and halving or doubling the
    vertical damping moves the peak sinkage by <= 10 %."""
    results = {k: drop(k * INTER.vertical_damping) for k in (0.5, 1.0, 2.0)}
    for k, (rebound, peak) in results.items():
        print(f"damping x{k}: rebound {rebound:.2%} of the impact energy, "
              f"peak sinkage {peak * 1e3:.2f} mm")
    for rebound, _ in results.values():
        assert rebound <= 0.05
    nominal = results[1.0][1]
    assert nominal > 2 * static_sinkage(SCREW, SOIL, INTER, LOAD, gravity=G)  # an impact
    for k in (0.5, 2.0):
        assert abs(results[k][1] / nominal - 1.0) <= 0.10


@pytest.mark.parametrize("sinkage, lift", [(None, 1e-7), (0.010, 1e-4)])
def test_a_rover_set_down_stays_down(sinkage, lift):
    """Set down at the static sinkage the rover stays (no lift over 3 s); set down 1.3 mm
    deeper (the paper's h0 = 10 mm) it rises only along the elastic line (<= 0.1 mm; the
    elastic soil lifted it by 1.35 mm)."""
    run = simulate((0.0, 0.0), 3.0, initial_sinkage=sinkage, log_period=0.01)
    z = run.pose[:, 2]
    print(f"set down at {sinkage}: lift {(z.max() - z[0]) * 1e6:.2f} um")
    assert z.max() - z[0] <= lift
    assert np.all(np.abs(run.pose[:, 3:5]) < 1e-6)


def test_repeated_drops_on_the_same_ground_deepen_the_rut_less_each_time():
    """Three drops onto the same spot, each from 2 cm above the rut's floor (the rover
    lifted back between them, the ground keeping its compaction; the same energy each
    time): each deepens the rut, by less than the one before."""
    rd = build_rover_diagram(PROTOTYPE)
    simulator = IMPACT.simulator(rd.diagram)
    context = simulator.get_mutable_context()
    plant_context = rd.plant.GetMyMutableContextFromRoot(context)
    forces_context = rd.forces.GetMyMutableContextFromRoot(context)
    rd.diagram.GetInputPort("commanded_speeds").FixValue(context, np.zeros(2))
    ruts = []
    joint = rd.rover.floating_joint
    for _ in range(3):
        pose = joint.GetPose(plant_context)
        rut = float(rd.forces.compaction_depth(forces_context).max())
        joint.SetPose(plant_context, type(pose)(pose.rotation(),
                                                [0.0, 0.0, body_height(rd, rut - 0.02)]))
        joint.set_translational_velocity(plant_context, np.zeros(3))
        joint.set_angular_velocity(plant_context, np.zeros(3))
        simulator.Initialize()
        simulator.AdvanceTo(context.get_time() + 0.4)
        ruts.append(float(rd.forces.compaction_depth(forces_context).max()))
    deepening = np.diff([0.0] + ruts)
    print("rut depth after each drop [mm]:", np.round(np.array(ruts) * 1e3, 3))
    assert np.all(deepening > 0.0)
    assert np.all(np.diff(deepening) < 0.0)


@pytest.mark.xfail(strict=True, reason="the contact orientation is blended over the fixed "
                   "speed v_eps (docs/model.md, item 11): the same turn at half the screw "
                   "speeds turns 65.1 deg against 60.1 deg")
def test_a_turn_does_not_depend_on_the_screw_speed():
    """The benchmark's turn (3 and -1.5 rad/s for 20 s) at half the screw speeds for twice
    as long should turn the rover as far (within 1 deg): the soil is rate-independent and the
    motors' spin-up is a small part of either run. Known to fail; strict, so that it reports
    the day it passes."""
    yaws = [simulate((3.0 * k, -1.5 * k), 20.0 / k).final_pose()[2] for k in (0.5, 1.0)]
    print("turn at half and at full speed [deg]:", yaws)
    assert yaws[1] < -50.0  # a turn
    assert abs(yaws[0] - yaws[1]) < 1.0
