"""Matplotlib figures: the paper's Figs. 6, 8(b), 9, 10 and 11 for both traction variants,
the closed loop, and the calibration fits against their data.

Figures 6, 8(b), 9 and 10 are geometry only (the same for both variants); Fig. 11 is drawn
once per variant. Everything is written as PNG with the Agg backend, whole or not at all
(:func:`rover.files.write_atomic`).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rover.calibration import wong_shear  # noqa: E402
from rover.files import write_atomic  # noqa: E402
from rover.geometry import entry_angle, shearing_distance_of, tangent_inclination  # noqa: E402
from rover.params import PAPER_INTERACTION, PAPER_SCREW, PAPER_SOIL  # noqa: E402
from rover.traction import traction_curve  # noqa: E402

ETAS_DEG = (5.0, 10.0, 16.0, 20.0, 30.0)  # Fig. 11(a): eta = 5 ~ 30 deg, Section 5.1
C3S = (0.2, 0.4, 0.6, 0.8)  # Fig. 11(b): c3 = 0.2 ~ 0.8
C4S = (0.01, 0.02, 0.03)  # Fig. 11(c): c4 = 0.01 ~ 0.03 m
FIG11_INTERACTION = replace(PAPER_INTERACTION, c3=0.2, c4=0.03)  # Fig. 11 captions
SLIP_MAX = {"paper": 1.0, "consistent": 0.995}  # see docs/model.md, "Fig. 11 near s = 1"


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    try:
        return write_atomic(path, lambda f: fig.savefig(f, format="png", dpi=110))
    finally:
        plt.close(fig)


def fig6(out: Path) -> Path:
    """theta_f against h / r, Eq. 11."""
    h_over_r = np.linspace(0.0, 1.0, 201)
    fig, ax = plt.subplots(figsize=(4.5, 3.5))
    ax.plot(h_over_r, np.degrees(entry_angle(h_over_r, 1.0)))
    ax.axhline(45.0, color="0.7", lw=0.8)
    ax.axvline(1 - np.cos(np.pi / 4), color="0.7", lw=0.8)
    ax.set(xlabel="h / r", ylabel="theta_f [deg]", title="Fig. 6: entry angle (Eq. 11)")
    return _save(fig, out / "fig06_entry_angle.png")


def fig8b(out: Path) -> Path:
    """d_s against eta for the Section 5.1 screw, Eq. 28-29."""
    eta_deg = np.linspace(1.0, 89.0, 400)
    d_s = shearing_distance_of(PAPER_SCREW.r, PAPER_SCREW.r1, np.radians(eta_deg))
    fig, ax = plt.subplots(figsize=(4.5, 3.5))
    ax.plot(eta_deg, d_s * 1e3)
    ax.axvline(45.0, color="0.7", lw=0.8)
    ax.set(xlabel="eta [deg]", ylabel="d_s [mm]", yscale="log",
           title="Fig. 8(b): effective shearing distance")
    return _save(fig, out / "fig08b_shearing_distance.png")


def fig9(out: Path) -> Path:
    """Active angle components: cos/sin of theta (circle) and of xi (ellipse, Eq. 20)."""
    theta = np.linspace(0.0, np.pi / 2, 200)
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.5), sharey=True)
    for ax, fn, name in ((axes[0], np.cos, "shear: cos"), (axes[1], np.sin, "normal: sin")):
        ax.plot(np.degrees(theta), fn(theta), "k", label="circle (theta)")
        for eta in ETAS_DEG:
            ax.plot(np.degrees(theta), fn(tangent_inclination(theta, np.radians(eta))),
                    label=f"ellipse, eta = {eta:g} deg")
        ax.set(xlabel="theta [deg]", title=f"Fig. 9: {name}")
    axes[0].legend(fontsize=7)
    return _save(fig, out / "fig09_angle_components.png")


def fig10(out: Path) -> Path:
    """Integrated components for tau = sigma tan(phi): circle against ellipse."""
    theta = np.linspace(0.0, np.pi / 2, 200)
    tphi = np.tan(PAPER_SOIL.phi)

    def integrated(angle):  # int_0^a (tan(phi) cos x - sin x) dx
        return tphi * np.sin(angle) - (1.0 - np.cos(angle))

    fig, axes = plt.subplots(1, 3, figsize=(11, 3.5))
    h_over_r = 1.0 - np.cos(theta)
    axes[0].plot(h_over_r, integrated(theta), "k", label="circle")
    axes[0].plot(h_over_r, integrated(tangent_inclination(theta, PAPER_SCREW.eta)),
                 label=f"ellipse, eta = {PAPER_SCREW.eta_deg:g} deg")
    axes[0].set(xlabel="h / r", title="Fig. 10(a): comparison")
    axes[0].legend(fontsize=7)
    axes[1].plot(np.degrees(theta), integrated(theta), "k")
    axes[1].set(xlabel="theta [deg]", title="Fig. 10(b): circular surface")
    for eta in ETAS_DEG:
        axes[2].plot(np.degrees(theta), integrated(tangent_inclination(theta, np.radians(eta))),
                     label=f"eta = {eta:g} deg")
    axes[2].set(xlabel="theta [deg]", title="Fig. 10(c): elliptic surface")
    axes[2].legend(fontsize=7)
    return _save(fig, out / "fig10_integrated_components.png")


def fig11(out: Path, variant: str) -> Path:
    """F_x against s_x with varying eta, c3 and c4 (Section 5.1 parameters)."""
    slip = np.linspace(0.0, SLIP_MAX[variant], 99)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharey=True)
    panels = (
        ("(a) eta, c3 = 0.2, c4 = 0.03", "eta = {:g} deg", ETAS_DEG,
         lambda v: (replace(PAPER_SCREW, eta_deg=v), FIG11_INTERACTION)),
        ("(b) c3, eta = 16 deg, c4 = 0.03", "c3 = {:g}", C3S,
         lambda v: (PAPER_SCREW, replace(FIG11_INTERACTION, c3=v))),
        ("(c) c4, eta = 16 deg, c3 = 0.2", "c4 = {:g} m", C4S,
         lambda v: (PAPER_SCREW, replace(FIG11_INTERACTION, c4=v))),
    )
    for ax, (title, label, values, make) in zip(axes, panels, strict=True):
        for value in values:
            screw, inter = make(value)
            curve = traction_curve(variant, screw, PAPER_SOIL, inter, slip)
            ax.plot(slip, curve.Fx, label=label.format(value))
        ax.axhline(0.0, color="0.7", lw=0.8)
        ax.set(xlabel="slip s_x", title=f"Fig. 11{title}")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("F_x [N]")
    fig.suptitle(f"{variant} variant")
    return _save(fig, out / f"fig11_{variant}.png")


def paper_figures(out: str | Path) -> list[Path]:
    """Write every reproduced figure into ``out``; returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return [fig6(out), fig8b(out), fig9(out), fig10(out), fig11(out, "paper"),
            fig11(out, "consistent")]


def closed_loop_figure(result, path: str | Path, title: str = "") -> Path:
    """Path planned vs driven, and screw speeds, slip and sinkage against time (PNG)."""
    fig, axes = plt.subplots(1, 4, figsize=(15, 3.6))
    ax = axes[0]
    ax.plot(result.plan.x[:, 0], result.plan.x[:, 1], "--", color="tab:blue", label="planned")
    ax.plot(result.pose[:, 0], result.pose[:, 1], color="tab:red", label="driven")
    ax.plot(*result.plan.goal[:2], "k+", ms=12, label="goal")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="path", aspect="equal")
    ax.legend(fontsize=7)
    for k, (side, colour) in enumerate((("left", "tab:orange"), ("right", "tab:green"))):
        axes[1].plot(result.plan.t, result.plan.x[:, 6 + k], "--", color=colour,
                     label=f"{side} planned")
        axes[1].plot(result.t, result.screw_speeds[:, k], color=colour, label=f"{side} driven")
        axes[2].plot(result.t, result.slip[k], color=colour, label=side)
        axes[3].plot(result.t, 1e3 * result.sinkage[k], color=colour, label=side)
        axes[3].axhline(1e3 * result.planned_peak_sinkage[side], color=colour, ls=":",
                        lw=0.8)
    axes[1].set(xlabel="t [s]", ylabel="screw speed [rad/s]", title="screw speeds")
    axes[2].set(xlabel="t [s]", ylabel="axial slip s_x", title="slip (Eq. 3)")
    axes[3].set(xlabel="t [s]", ylabel="sinkage [mm]", title="sinkage (dotted: planned peak)")
    for ax in axes[1:]:
        ax.legend(fontsize=7)
    fig.suptitle(title)
    path = Path(path)
    return _save(fig, path)


def soil_fit_figures(calibration, plates, shears, stem: str | Path) -> list[Path]:
    """The soil calibration against its data: ``STEM-plates.png`` (Bekker, pressure against
    sinkage, the points kept before bearing failure filled), ``STEM-shear.png``
    (Janosi-Hanamoto and, if fitted, Wong's peak-residual law) and ``STEM-mohr-coulomb.png``
    (the peaks and the line)."""
    stem = Path(stem)
    bekker, shear = calibration.bekker, calibration.shear
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for k, p in enumerate(plates):
        colour, kept = f"C{k}", bekker.kept[p.name]
        ax.plot(1e3 * p.sinkage[:kept], 1e-3 * p.pressure[:kept], "o", color=colour, ms=4,
                label=f"{p.name} (b = {1e3 * p.width:.1f} mm)")
        ax.plot(1e3 * p.sinkage[kept:], 1e-3 * p.pressure[kept:], "o", color=colour, ms=4,
                mfc="none")
        z = np.linspace(0.0, p.sinkage[kept - 1], 100)
        ax.plot(1e3 * z, 1e-3 * bekker.pressure(p.width, z), "-", color=colour, lw=1.5)
    z_max = 1.6e3 * max(p.sinkage[bekker.kept[p.name] - 1] for p in plates)
    ax.set_xlim(0.0, z_max)
    ax.set_ylim(0.0, 1.3e-3 * max(float(np.max(p.pressure[p.sinkage * 1e3 <= z_max]))
                                  for p in plates))
    ax.set(xlabel="sinkage z [mm]", ylabel="pressure p [kPa]",
           title=f"Bekker: n = {bekker.n.value:.3g}, k_c = {bekker.k_c.value:.3g}, "
                 f"k_phi = {bekker.k_phi.value:.3g}")
    ax.title.set_fontsize(8)
    ax.legend(fontsize=7, title="filled: before bearing failure; lines: fit",
              title_fontsize=7)
    paths = [_save(fig, stem.with_name(stem.name + "-plates.png"))]

    fig, ax = plt.subplots(figsize=(5.5, 4))
    for k, t in enumerate(sorted(shears, key=lambda t: t.normal_stress)):
        colour, peak = f"C{k}", float(t.stress.max())
        ax.plot(1e3 * t.displacement, 1e-3 * t.stress, "o", color=colour, ms=3,
                label=f"sigma = {1e-3 * t.normal_stress:.3g} kPa")
        j = np.linspace(0.0, t.displacement[-1], 200)
        ax.plot(1e3 * j, 1e-3 * peak * (1.0 - np.exp(-j / shear.K.value)), "-", color=colour)
        if shear.K_w is not None:
            ax.plot(1e3 * j[1:], 1e-3 * wong_shear(j[1:], peak, shear.K_w.value,
                                                   shear.K_r.value), ":", color=colour)
    ax.set(xlabel="shear displacement j [mm]", ylabel="shear stress [kPa]",
           title=f"Janosi-Hanamoto K = {1e3 * shear.K.value:.3g} mm (solid)"
                 + ("" if shear.K_w is None else
                    f"; Wong K_w = {1e3 * shear.K_w.value:.3g} mm, "
                    f"K_r = {shear.K_r.value:.2f} (dotted)"))
    ax.title.set_fontsize(8)
    ax.legend(fontsize=6)
    paths.append(_save(fig, stem.with_name(stem.name + "-shear.png")))

    fig, ax = plt.subplots(figsize=(4.5, 4))
    sigma, peak = shear.peaks.T
    line = np.linspace(0.0, sigma.max() * 1.05, 50)
    ax.plot(1e-3 * sigma, 1e-3 * peak, "ko", label="peak shear stress")
    ax.plot(1e-3 * line, 1e-3 * (shear.c.value + line * np.tan(np.radians(
        shear.phi_deg.value))), "-", label=f"c = {1e-3 * shear.c.value:.3g} kPa, "
        f"phi = {shear.phi_deg.value:.3g} deg")
    ax.set(xlabel="normal stress [kPa]", ylabel="shear strength [kPa]", title="Mohr-Coulomb",
           xlim=(0, None), ylim=(0, None))
    ax.legend(fontsize=7)
    paths.append(_save(fig, stem.with_name(stem.name + "-mohr-coulomb.png")))
    return paths


def traction_fit_figure(bench, measured: dict, fitted: dict, path: str | Path) -> Path:
    """Bench data against the calibrated model: each measured column against slip, one
    colour per screw speed and load (``measured`` / ``fitted``: column -> array)."""
    fig, axes = plt.subplots(1, len(measured), figsize=(4.2 * len(measured), 3.6))
    groups = sorted(set(zip(bench.omega.tolist(), bench.load.tolist(), strict=True)))
    for ax, (column, data) in zip(axes, measured.items(), strict=True):
        for k, (w, load) in enumerate(groups):
            sel = (bench.omega == w) & (bench.load == load)
            order = np.argsort(bench.slip[sel])
            ax.plot(bench.slip[sel][order], data[sel][order], "o", color=f"C{k % 10}", ms=3,
                    label=f"{w:g} rad/s, {load:g} N")
            ax.plot(bench.slip[sel][order], fitted[column][sel][order], "-",
                    color=f"C{k % 10}")
        ax.set(xlabel="slip s", ylabel=column, title=f"{column}: data (o), fitted model (-)")
        ax.title.set_fontsize(8)
    axes[0].legend(fontsize=6)
    return _save(fig, Path(path))
