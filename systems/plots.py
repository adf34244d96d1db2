"""Matplotlib figures: the paper's Figs. 6, 8(b), 9, 10 and 11 for both traction variants,
a simulated or tracked run, and the calibration fits against their data.

Every helper builds a :class:`matplotlib.figure.Figure` without pyplot and returns it, so
importing this module selects no backend: a notebook shows the returned figure inline, a
script or command saves it (``path=`` / ``out=``; PNG, whole or not at all through
:func:`rover.files.write_atomic`). Figures 6, 8(b), 9 and 10 are geometry only (the same
for both variants); Fig. 11 is drawn once per variant. Each paper figure carries a caption:
what the paper's original shows, and what differs here (:data:`CAPTIONS`).
"""

from __future__ import annotations

import textwrap
from dataclasses import replace
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from rover.calibration import wong_shear
from rover.files import write_atomic
from rover.geometry import entry_angle, shearing_distance_of, tangent_inclination
from rover.params import PAPER_INTERACTION, PAPER_SCREW, PAPER_SOIL
from rover.traction import traction_curve

ETAS_DEG = (5.0, 10.0, 16.0, 20.0, 30.0)  # Fig. 11(a): eta = 5 ~ 30 deg, Section 5.1
C3S = (0.2, 0.4, 0.6, 0.8)  # Fig. 11(b): c3 = 0.2 ~ 0.8
C4S = (0.01, 0.02, 0.03)  # Fig. 11(c): c4 = 0.01 ~ 0.03 m
DPI = 110  # of the PNG files
FONT = 9  # legend and caption size [pt]

#: What each of the paper's figures shows, and what differs in ours.
CAPTIONS = {
    "fig06": "Paper's Fig. 6: the entry angle theta_f of the contact against the sinkage "
             "ratio h / r (Eq. 11). Ours: the same closed form, "
             "redrawn; grey lines mark theta_f = 45 deg at h / r = 1 - cos 45 deg.",
    "fig08b": "Paper's Fig. 8(b): the effective shearing distance d_s against the blade "
              "slope angle eta for the Section 5.1 screw (Eq. 28-29). Ours: the same "
              "equations on a log scale in mm; d_s switches branch at eta = 45 deg.",
    "fig09": "Paper's Fig. 9: the shear (cos) and normal (sin) angle components on a "
             "circular surface (theta) and on the blade's elliptic surface (xi, Eq. 20) "
             "for eta = 5-30 deg. Ours: the same functions, redrawn.",
    "fig10": "Paper's Fig. 10: the integrated component tan(phi) sin - (1 - cos) for "
             "tau = sigma tan(phi), (a) circle against ellipse against h / r, (b) circular, "
             "(c) elliptic surface for eta = 5-30 deg. Ours: the same integrals, Section 5.1 "
             "soil.",
    "fig11_paper": "Paper's Fig. 11: tractive effort F_x of one unit against slip s_x, "
                   "(a) eta = 5-30 deg, (b) c3 = 0.2-0.8, (c) c4 = 0.01-0.03 m, the others "
                   "at eta = 16 deg, c3 = 0.2, c4 = 0.03 m, omega = pi/2 rad/s. Ours: the "
                   "paper's Eq. 1-33 as printed, with the readings P1-P6 of docs/model.md; "
                   "at high slip larger eta gives smaller F_x, opposite to the paper's text.",
    "fig11_consistent": "Paper's Fig. 11: tractive effort F_x of one unit against slip s_x, "
                        "(a) eta = 5-30 deg, (b) c3 = 0.2-0.8, (c) c4 = 0.01-0.03 m, the "
                        "others at eta = 16 deg, c3 = 0.2, c4 = 0.03 m. Ours: the consistent "
                        "model (docs/model.md), with end-face bulldozing the paper does not "
                        "have: F_x < 0 near zero slip and for eta <= 10 deg, a maximum near "
                        "s = 0.5; it reproduces the paper's four Section 5.2 statements.",
}


class PlotFigure(Figure):
    """A Figure that a notebook shows inline as PNG, whether or not pyplot is imported."""

    def _repr_png_(self) -> bytes:
        import io

        buffer = io.BytesIO()
        self.savefig(buffer, format="png", dpi=DPI, bbox_inches="tight", pad_inches=0.1)
        return buffer.getvalue()


def _figure(width: float, height: float, rows: int = 1, cols: int = 1, **kw):
    """A pyplot-free Figure ``width`` x ``height`` inches and its axes (a 2-D array of them
    with ``grid=True``)."""
    fig = PlotFigure(figsize=(width, height), layout="constrained")
    return fig, fig.subplots(rows, cols, squeeze=not kw.pop("grid", False), **kw)


def _caption(fig: Figure, key: str) -> Figure:
    """Write ``CAPTIONS[key]`` under the figure (kept by the tight bounding box on save)."""
    width = int(fig.get_figwidth() * 72 / (0.55 * FONT))  # characters on a line
    fig.text(0.0, 0.0, textwrap.fill(CAPTIONS[key], width), fontsize=FONT, va="top",
             ha="left", transform=fig.transFigure)
    fig.caption = CAPTIONS[key]
    return fig


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as PNG to ``path`` (whole or not at all); returns the path."""
    return write_atomic(Path(path), lambda f: fig.savefig(f, format="png", dpi=DPI,
                                                          bbox_inches="tight", pad_inches=0.1))


def _maybe_save(fig: Figure, out: str | Path | None, name: str) -> Figure:
    if out is not None:
        save(fig, Path(out) / name)
    return fig


def fig6(out: str | Path | None = None) -> Figure:
    """theta_f against h / r, Eq. 11 (saved as ``fig06_entry_angle.png`` in ``out``)."""
    h_over_r = np.linspace(0.0, 1.0, 201)
    fig, ax = _figure(4.5, 3.5)
    ax.plot(h_over_r, np.degrees(entry_angle(h_over_r, 1.0)))
    ax.axhline(45.0, color="0.7", lw=0.8)
    ax.axvline(1 - np.cos(np.pi / 4), color="0.7", lw=0.8)
    ax.set(xlabel="sinkage ratio h / r [-]", ylabel="entry angle theta_f [deg]",
           title="Fig. 6: entry angle (Eq. 11)", xlim=(0, 1), ylim=(0, 90))
    return _maybe_save(_caption(fig, "fig06"), out, "fig06_entry_angle.png")


def fig8b(out: str | Path | None = None) -> Figure:
    """d_s against eta for the Section 5.1 screw, Eq. 28-29."""
    eta_deg = np.linspace(1.0, 89.0, 400)
    d_s = shearing_distance_of(PAPER_SCREW.r, PAPER_SCREW.r1, np.radians(eta_deg))
    fig, ax = _figure(4.5, 3.5)
    ax.plot(eta_deg, d_s * 1e3)
    ax.axvline(45.0, color="0.7", lw=0.8)
    ax.set(xlabel="blade slope angle eta [deg]", ylabel="shearing distance d_s [mm]",
           yscale="log", title="Fig. 8(b): effective shearing distance", xlim=(0, 90))
    return _maybe_save(_caption(fig, "fig08b"), out, "fig08b_shearing_distance.png")


def fig9(out: str | Path | None = None) -> Figure:
    """Active angle components: cos/sin of theta (circle) and of xi (ellipse, Eq. 20)."""
    theta = np.linspace(0.0, np.pi / 2, 200)
    fig, axes = _figure(9.0, 3.8, 1, 2, sharey=True)
    for ax, fn, name in ((axes[0], np.cos, "shear: cos"), (axes[1], np.sin, "normal: sin")):
        ax.plot(np.degrees(theta), fn(theta), "k", label="circle (theta)")
        for eta in ETAS_DEG:
            ax.plot(np.degrees(theta), fn(tangent_inclination(theta, np.radians(eta))),
                    label=f"ellipse, eta = {eta:g} deg")
        ax.set(xlabel="angle theta [deg]", title=f"Fig. 9: {name}", xlim=(0, 90))
    axes[0].set_ylabel("component [-]")
    axes[1].legend(fontsize=FONT)
    return _maybe_save(_caption(fig, "fig09"), out, "fig09_angle_components.png")


def fig10(out: str | Path | None = None) -> Figure:
    """Integrated components for tau = sigma tan(phi): circle against ellipse."""
    theta = np.linspace(0.0, np.pi / 2, 200)
    tphi = np.tan(PAPER_SOIL.phi)

    def integrated(angle):  # int_0^a (tan(phi) cos x - sin x) dx
        return tphi * np.sin(angle) - (1.0 - np.cos(angle))

    fig, axes = _figure(12.0, 3.8, 1, 3)
    h_over_r = 1.0 - np.cos(theta)
    axes[0].plot(h_over_r, integrated(theta), "k", label="circle")
    axes[0].plot(h_over_r, integrated(tangent_inclination(theta, PAPER_SCREW.eta)),
                 label=f"ellipse, eta = {PAPER_SCREW.eta_deg:g} deg")
    axes[0].set(xlabel="sinkage ratio h / r [-]", ylabel="integrated component [-]",
                title="Fig. 10(a): comparison")
    axes[0].legend(fontsize=FONT)
    axes[1].plot(np.degrees(theta), integrated(theta), "k")
    axes[1].set(xlabel="angle theta [deg]", ylabel="integrated component [-]",
                title="Fig. 10(b): circular surface")
    for eta in ETAS_DEG:
        axes[2].plot(np.degrees(theta), integrated(tangent_inclination(theta, np.radians(eta))),
                     label=f"eta = {eta:g} deg")
    axes[2].set(xlabel="angle theta [deg]", ylabel="integrated component [-]",
                title="Fig. 10(c): elliptic surface")
    axes[2].legend(fontsize=FONT)
    return _maybe_save(_caption(fig, "fig10"), out, "fig10_integrated_components.png")


def fig11(variant: str, out: str | Path | None = None) -> Figure:
    """F_x against s_x with varying eta, c3 and c4, the rest at the Section 5 setting
    (``PAPER_INTERACTION``: the Fig. 11 captions' eta = 16 deg, c3 = 0.2, c4 = 0.03 m)."""
    slip = np.linspace(0.0, 1.0, 101)
    fig, axes = _figure(13.5, 4.2, 1, 3, sharey=True)
    panels = (
        ("(a) eta; c3 = 0.2, c4 = 0.03 m", "eta = {:g} deg", ETAS_DEG,
         lambda v: (replace(PAPER_SCREW, eta_deg=v), PAPER_INTERACTION)),
        ("(b) c3; eta = 16 deg, c4 = 0.03 m", "c3 = {:g}", C3S,
         lambda v: (PAPER_SCREW, replace(PAPER_INTERACTION, c3=v))),
        ("(c) c4; eta = 16 deg, c3 = 0.2", "c4 = {:g} m", C4S,
         lambda v: (PAPER_SCREW, replace(PAPER_INTERACTION, c4=v))),
    )
    for ax, (title, label, values, make) in zip(axes, panels, strict=True):
        for value in values:
            screw, inter = make(value)
            curve = traction_curve(variant, screw, PAPER_SOIL, inter, slip)
            ax.plot(slip, curve.Fx, label=label.format(value))
        ax.axhline(0.0, color="0.7", lw=0.8)
        ax.set(xlabel="slip s_x [-]", title=f"Fig. 11{title}", xlim=(0, 1))
        ax.legend(fontsize=FONT)
    axes[0].set_ylabel("tractive effort F_x [N]")
    fig.suptitle(f"{variant} variant, one unit, omega = pi/2 rad/s")
    return _maybe_save(_caption(fig, f"fig11_{variant}"), out, f"fig11_{variant}.png")


#: file name of each paper figure, in the order of paper_figures
PAPER_FIGURES = {"fig06": "fig06_entry_angle.png", "fig08b": "fig08b_shearing_distance.png",
                 "fig09": "fig09_angle_components.png",
                 "fig10": "fig10_integrated_components.png",
                 "fig11_paper": "fig11_paper.png", "fig11_consistent": "fig11_consistent.png"}


def paper_figures(out: str | Path) -> list[Path]:
    """Write every reproduced figure into ``out`` (created); returns the paths, in the order
    of :data:`PAPER_FIGURES`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for make in (fig6, fig8b, fig9, fig10):
        make(out)
    fig11("paper", out)
    fig11("consistent", out)
    return [out / name for name in PAPER_FIGURES.values()]


# --- a run: open loop or tracked -----------------------------------------------------------

def _limits(ax, *xy: np.ndarray, margin: float, least: float) -> None:
    """Equal-scale limits around the points, at least ``least`` metres wide each way, so
    that a straight path is not squashed to a sliver nor its axis labelled at 1e-12."""
    pts = np.concatenate([np.asarray(p, dtype=float).reshape(-1, 2) for p in xy])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    half = 0.5 * max(least, float(np.max(hi - lo))) + margin
    mid = 0.5 * (lo + hi)
    ax.set(xlim=(mid[0] - half, mid[0] + half), ylim=(mid[1] - half, mid[1] + half),
           aspect="equal")


def unit_tracks(pose: np.ndarray, vehicle) -> np.ndarray:
    """World x-y of each unit's axis midpoint along a run, ``(2, N, 2)`` (left, right)."""
    x, y, yaw = pose[:, 0], pose[:, 1], pose[:, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    out = []
    for unit in (vehicle.left, vehicle.right):
        bx, by = unit.mounting[0], unit.mounting[1]
        out.append(np.column_stack([x + c * bx - s * by, y + s * bx + c * by]))
    return np.array(out)


def axial_speeds(t: np.ndarray, pose: np.ndarray, vehicle) -> np.ndarray:
    """Speed of each unit's axis midpoint over the ground along the body's x [m/s],
    ``(2, N)``: the body's velocity plus yaw rate x mounting, from the sampled poses."""
    vx, vy = np.gradient(pose[:, 0], t), np.gradient(pose[:, 1], t)
    wz = np.gradient(pose[:, 2], t)
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    forward = c * vx + s * vy  # body velocity along the body's x
    return np.array([forward - wz * unit.mounting[1] for unit in (vehicle.left, vehicle.right)])


def ideal_axial_speeds(screw_speeds: np.ndarray, vehicle) -> np.ndarray:
    """The no-slip axial speed of each unit, chi p omega / 2 pi (Eq. 3 at s = 0) [m/s]."""
    return np.array([unit.screw.chi * unit.screw.pitch * screw_speeds[:, k] / (2 * np.pi)
                     for k, unit in enumerate((vehicle.left, vehicle.right))])


SIDE_COLOURS = (("left", "tab:orange"), ("right", "tab:green"))


def run_figure(t, pose, screw_speeds, slip, sinkage, vehicle, *, title: str = "",
               planned=None, goal=None, path: str | Path | None = None) -> Figure:
    """The figure of a run: path, yaw, screw speeds, axial speed against the no-slip one,
    slip, and sinkage along each unit's track.

    ``pose`` is ``(N, 3)`` x [m], y [m], yaw [rad]; ``screw_speeds`` ``(N, 2)`` [rad/s];
    ``slip`` and ``sinkage`` ``(2, N)`` [-], [m]; ``planned`` optionally a plan with ``t``
    and ``x`` (x, y, yaw, ..., the screw speeds in columns 6-7), drawn dashed; ``goal`` an
    (x, y, yaw) to mark. Saved as PNG to ``path`` if given.
    """
    t, pose = np.asarray(t, float), np.asarray(pose, float)
    fig, axes = _figure(15.0, 8.4, 2, 3, grid=True)
    (a_path, a_yaw, a_speed), (a_axial, a_slip, a_sink) = axes
    points = [pose[:, :2]]
    if planned is not None:
        a_path.plot(planned.x[:, 0], planned.x[:, 1], "--", color="tab:blue", lw=2,
                    label="planned")
        points.append(planned.x[:, :2])
        a_yaw.plot(planned.t, np.degrees(planned.x[:, 2]), "--", color="tab:blue", lw=2,
                   label="planned")
    a_path.plot(pose[:, 0], pose[:, 1], color="tab:red", lw=1.5, label="driven")
    a_path.plot(*pose[0, :2], "ko", ms=5, label="start")
    if goal is not None:
        a_path.plot(goal[0], goal[1], "k+", ms=14, mew=2, label="goal")
        points.append(np.asarray(goal[:2], float))
    _limits(a_path, *points, margin=0.05, least=vehicle.body_size[0])
    a_path.set(xlabel="x [m]", ylabel="y [m]", title="path of the body origin")
    a_path.legend(fontsize=FONT, loc="best")
    a_yaw.plot(t, np.degrees(pose[:, 2]), color="tab:red", label="driven")
    if goal is not None:
        a_yaw.axhline(np.degrees(goal[2]), color="k", ls=":", lw=1, label="goal")
    a_yaw.set(xlabel="time t [s]", ylabel="yaw [deg]", title="heading")
    span = np.ptp(np.degrees(pose[:, 2]))
    if span < 2.0:  # a straight or sideways run: do not magnify numerical noise
        mid = float(np.degrees(np.mean(pose[:, 2])))
        a_yaw.set_ylim(mid - 5.0, mid + 5.0)
    a_yaw.legend(fontsize=FONT)
    ideal = ideal_axial_speeds(np.asarray(screw_speeds), vehicle)
    axial = axial_speeds(t, pose, vehicle)
    for k, (side, colour) in enumerate(SIDE_COLOURS):
        if planned is not None:
            a_speed.plot(planned.t, planned.x[:, 6 + k], "--", color=colour,
                         label=f"{side} planned")
        a_speed.plot(t, screw_speeds[:, k], color=colour, label=f"{side} driven")
        a_axial.plot(t, 1e3 * axial[k], color=colour, label=f"{side} over the ground")
        a_axial.plot(t, 1e3 * ideal[k], ":", color=colour, lw=2,
                     label=f"{side} without slip, p omega / 2 pi")
        a_slip.plot(t, slip[k], color=colour, label=side)
    a_speed.set(xlabel="time t [s]", ylabel="screw speed [rad/s]", title="screw speeds")
    a_axial.set(xlabel="time t [s]", ylabel="axial speed [mm/s]",
                title="axial speed of each unit against no slip")
    a_slip.set(xlabel="time t [s]", ylabel="axial slip s_x [-]", title="slip (Eq. 3)",
               ylim=(min(-0.05, float(np.min(slip)) - 0.05),
                     max(1.0, float(np.max(slip)) + 0.05)))
    for ax in (a_speed, a_axial, a_slip):
        ax.legend(fontsize=FONT)
    tracks = unit_tracks(pose, vehicle)
    depth = 1e3 * np.asarray(sinkage)
    scatter = None
    for k, (side, _) in enumerate(SIDE_COLOURS):
        scatter = a_sink.scatter(tracks[k, :, 0], tracks[k, :, 1], c=depth[k], s=6,
                                 cmap="viridis", vmin=0.0, vmax=float(depth.max()) or 1.0)
        a_sink.annotate(side, tracks[k, -1], fontsize=FONT, xytext=(4, 4),
                        textcoords="offset points")
    _limits(a_sink, *tracks, margin=0.05, least=vehicle.body_size[0])
    a_sink.set(xlabel="x [m]", ylabel="y [m]", title="sinkage along each unit's track")
    fig.colorbar(scatter, ax=a_sink, label="sinkage h [mm]")
    if title:
        fig.suptitle(title)
    return fig if path is None else _saved(fig, path)


def _save_path(fig: Figure, path: str | Path) -> Path:
    return save(fig, path)


def _saved(fig: Figure, path: str | Path) -> Figure:
    save(fig, path)
    return fig


def closed_loop_figure(result, path: str | Path | None = None, title: str = "",
                       scenario=None) -> Figure:
    """:func:`run_figure` of a tracked run (:class:`systems.closed_loop.ClosedLoopResult`);
    ``scenario`` the vehicle's (default: the prototype preset)."""
    from rover.scenario import resolve

    vehicle = resolve(scenario).vehicle
    fig = run_figure(result.t, result.pose, result.screw_speeds, result.slip, result.sinkage,
                     vehicle, title=title, planned=result.plan, goal=result.plan.goal)
    a_sink = fig.axes[5]
    for k, (side, colour) in enumerate(SIDE_COLOURS):
        a_sink.plot([], [], color=colour, label=f"{side}: peak {1e3 * result.sinkage[k].max():.1f} "
                    f"mm, planned {1e3 * result.planned_peak_sinkage[side]:.1f} mm")
    a_sink.legend(fontsize=FONT, loc="best")
    return fig if path is None else _saved(fig, path)


def simulation_figure(result, scenario=None, title: str = "",
                      path: str | Path | None = None) -> Figure:
    """:func:`run_figure` of an open-loop run (:class:`systems.simulation.SimulationResult`)."""
    from rover.scenario import resolve

    vehicle = resolve(scenario).vehicle
    pose = np.column_stack([result.pose[:, 0], result.pose[:, 1], np.unwrap(result.pose[:, 5])])
    return run_figure(result.t, pose, result.screw_speeds, result.logs["slip"],
                      result.logs["sinkage"], vehicle, title=title, path=path)


# --- calibration ---------------------------------------------------------------------------

def soil_fit_figures(calibration, plates, shears, stem: str | Path) -> list[Path]:
    """The soil calibration against its data: ``STEM-plates.png`` (Bekker, pressure against
    sinkage, the points kept before bearing failure filled), ``STEM-shear.png``
    (Janosi-Hanamoto and, if fitted, Wong's peak-residual law) and ``STEM-mohr-coulomb.png``
    (the peaks and the line)."""
    stem = Path(stem)
    bekker, shear = calibration.bekker, calibration.shear
    fig, ax = _figure(5.5, 4)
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
    paths = [_save_path(fig, stem.with_name(stem.name + "-plates.png"))]

    fig, ax = _figure(5.5, 4)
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
    paths.append(_save_path(fig, stem.with_name(stem.name + "-shear.png")))

    fig, ax = _figure(4.5, 4)
    sigma, peak = shear.peaks.T
    line = np.linspace(0.0, sigma.max() * 1.05, 50)
    ax.plot(1e-3 * sigma, 1e-3 * peak, "ko", label="peak shear stress")
    ax.plot(1e-3 * line, 1e-3 * (shear.c.value + line * np.tan(np.radians(
        shear.phi_deg.value))), "-", label=f"c = {1e-3 * shear.c.value:.3g} kPa, "
        f"phi = {shear.phi_deg.value:.3g} deg")
    ax.set(xlabel="normal stress [kPa]", ylabel="shear strength [kPa]", title="Mohr-Coulomb",
           xlim=(0, None), ylim=(0, None))
    ax.legend(fontsize=7)
    paths.append(_save_path(fig, stem.with_name(stem.name + "-mohr-coulomb.png")))
    return paths


def traction_fit_figure(bench, measured: dict, fitted: dict, path: str | Path) -> Path:
    """Bench data against the calibrated model: each measured column against slip, one
    colour per screw speed and load (``measured`` / ``fitted``: column -> array)."""
    fig, axes = _figure(4.2 * len(measured), 3.6, 1, len(measured), grid=True)
    axes = axes[0]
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
    return _save_path(fig, Path(path))
