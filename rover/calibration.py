"""Calibration from measurements: soil parameters from laboratory tests, interaction
coefficients from single-unit test-bench data (docs/calibration.md).

Soil (:func:`calibrate_soil`), as terramechanics practice identifies it:

* Bekker's pressure-sinkage law ``p = (k_c / b + k_phi) z^n`` (Eq. 10 of the paper) fitted
  jointly to plate load-penetration curves of two or more plate sizes, each curve up to its
  bearing failure (:func:`bearing_failure`); b is the plate's width, the radius of a circular
  plate (Bekker 1969; Wong 2008, Section 2.2);
* Mohr-Coulomb ``tau_max = c + sigma tan(phi)`` (Eq. 14) through the peak shear stress of
  direct-shear curves at three or more normal stresses, and the Janosi-Hanamoto modulus K
  (Eq. 13) fitted jointly to their rising parts; where the curves peak and drop, Wong's
  peak-residual law (Wong 2008, Eq. 2.60) is fitted as well and reported (the model itself
  uses Janosi-Hanamoto with the peak strength).

Traction (:func:`calibrate_traction`): the interaction coefficients that a bench of one
screw unit (slip, screw speed and normal load held; thrust, torque and optionally sinkage
measured) can determine, fitted to the consistent model at its vertical balance, with an
identifiability report.

Every fit is nonlinear least squares (``scipy.optimize.least_squares``) with standard errors
from the Jacobian at the solution, ``cov = s^2 (J^T J)^-1``, and 95 % intervals from
Student's t. Input that cannot identify a parameter raises ``ValueError`` naming it.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from rover.params import G_EARTH, Interaction, Screw, Soil, check_range

PLATE_COLUMNS = ("sinkage_m", "load_N")
SHEAR_COLUMNS = ("shear_displacement_m", "shear_stress_Pa")
BENCH_COLUMNS = ("slip", "screw_speed_rad_s", "normal_load_N", "thrust_N", "torque_N_m")
BENCH_SINKAGE = "sinkage_m"  # optional bench column
#: The local exponent d ln W / d ln z below which a plate curve has failed in bearing (it is
#: n along a Bekker curve; it falls towards 0 as the soil under the plate shears out).
FAILURE_EXPONENT = 0.15
#: Interaction coefficients a single-unit bench can inform, with the range each is fitted in.
TRACTION_PARAMETERS = {"c1": (0.0, 1.0), "c2": (-1.0, 1.0), "c3": (0.0, 1.0),
                       "c4": (0.0, 0.2), "blade_shear_ratio": (0.0, 1.0),
                       "bulldozing": (0.0, 10.0)}


@dataclass(frozen=True)
class Estimate:
    """A fitted parameter: value, standard error and 95 % interval, in the parameter's unit."""

    value: float
    stderr: float
    low: float
    high: float

    def as_dict(self) -> dict:
        return {"value": self.value, "stderr": self.stderr, "ci95": [self.low, self.high]}


def _estimates(x: np.ndarray, cov: np.ndarray, dof: int) -> list[Estimate]:
    from scipy.stats import t

    half = t.ppf(0.975, max(dof, 1))
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return [Estimate(float(v), float(e), float(v - half * e), float(v + half * e))
            for v, e in zip(x, se, strict=True)]


def _covariance(jac: np.ndarray, residuals: np.ndarray, dof: int) -> np.ndarray:
    """``s^2 (J^T J)^+`` with ``s^2 = RSS / dof`` (inf where J^T J is singular)."""
    s2 = float(residuals @ residuals) / max(dof, 1)
    jtj = jac.T @ jac
    cov = np.linalg.pinv(jtj) * s2
    singular = np.linalg.matrix_rank(jtj) < jtj.shape[0]
    return np.full_like(cov, np.inf) if singular else cov


# --- reading measurements --------------------------------------------------------------------


def read_table(path: str | Path, columns: tuple[str, ...], optional: tuple[str, ...] = (),
               *, signed: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Numeric columns of a CSV file with a header row (SI units, names as in ``columns``).

    ``ValueError`` naming the file (and the row and column) for a missing file, a missing
    column, a value that is not a finite number, a negative value in a column not listed
    in ``signed``, or fewer than three rows.
    """
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (FileNotFoundError, IsADirectoryError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: cannot read ({type(err).__name__})") from None
    if not rows:
        raise ValueError(f"{path}: empty file")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in columns if c not in header]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)} (header must name "
                         f"{', '.join(columns)}; found {', '.join(header) or 'nothing'})")
    wanted = [c for c in (*columns, *optional) if c in header]
    out = {c: [] for c in wanted}
    for number, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        for c in wanted:
            cell = row[header.index(c)].strip() if header.index(c) < len(row) else ""
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value) or (value < 0.0 and c not in signed):
                raise ValueError(f"{path}: row {number}, column {c} must be a finite "
                                 f"{'number' if c in signed else 'number >= 0'}, got {cell!r}")
            out[c].append(value)
    if len(out[columns[0]]) < 3:
        raise ValueError(f"{path}: needs at least 3 data rows, got {len(out[columns[0]])}")
    return {c: np.asarray(v) for c, v in out.items()}


@dataclass(frozen=True)
class PlateTest:
    """A plate load-penetration curve: sinkage [m] against load [N] of one plate."""

    name: str
    width: float  # Bekker's b: width of a rectangular plate, radius of a circular one [m]
    area: float  # [m^2]
    sinkage: np.ndarray  # [m]
    load: np.ndarray  # [N]
    unit_weight: float | None = None  # of the bed [N/m^3], if known

    @property
    def pressure(self) -> np.ndarray:
        return self.load / self.area


@dataclass(frozen=True)
class ShearTest:
    """A direct-shear curve at constant normal stress."""

    name: str
    normal_stress: float  # [Pa]
    displacement: np.ndarray  # [m]
    stress: np.ndarray  # shear stress [Pa]


def read_tests(path: str | Path) -> dict[str, dict[str, str]]:
    """The rows of a ``tests.csv`` index (docs/calibration.md), keyed by file name."""
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (FileNotFoundError, IsADirectoryError, UnicodeDecodeError) as err:
        raise ValueError(f"--tests {path}: cannot read ({type(err).__name__})") from None
    if not rows or "file" not in rows[0]:
        raise ValueError(f"--tests {path}: needs a header row with a 'file' column")
    return {r["file"]: r for r in rows}


def _number(row: dict, key: str, where: str, *, required: bool = True) -> float | None:
    try:
        value = float(row.get(key) or "nan")
    except ValueError:
        value = math.nan
    if math.isfinite(value) and value > 0.0:
        return value
    if required:
        raise ValueError(f"{where}: tests.csv must give {key} > 0 for it, got "
                         f"{row.get(key)!r}")
    return None


def _entry(tests: dict, path: Path, kind: str) -> dict:
    row = tests.get(path.name)
    if row is None:
        raise ValueError(f"{path}: not listed in tests.csv (its 'file' column)")
    if row.get("kind", kind) != kind:
        raise ValueError(f"{path}: tests.csv lists it as a {row.get('kind')!r} test, not {kind}")
    return row


def plate_width(width: float, area: float) -> float:
    """Bekker's b of a plate from tests.csv's width and area [m]: the width of a rectangular
    plate, the radius of a circular one (area = pi width^2 / 4 within 2 %)."""
    circular = abs(area / (math.pi * width**2 / 4.0) - 1.0) < 0.02
    return 0.5 * width if circular else width


def _axis(path: Path, data: dict, column: str) -> np.ndarray:
    """A test's displacement column [m]: increasing, and not plainly in millimetres."""
    values = data[column]
    if values.max() > 1.0:
        raise ValueError(f"{path}: {column} reaches {values.max():g}, more than 1 m; is the "
                         "column in millimetres? (SI units: metres)")
    if np.any(np.diff(values) <= 0.0):
        raise ValueError(f"{path}: {column} must increase from row to row")
    return values


def read_plate(path: str | Path, tests: dict) -> PlateTest:
    """A plate test from its CSV file (``sinkage_m, load_N``) and its row of tests.csv."""
    path = Path(path)
    row = _entry(tests, path, "plate")
    width = _number(row, "plate_width_m", str(path))
    area = _number(row, "plate_area_m2", str(path))
    data = read_table(path, PLATE_COLUMNS)
    z, load = _axis(path, data, "sinkage_m"), data["load_N"]
    if load[-1] <= load[0] or np.argmax(load) == 0:
        raise ValueError(f"{path}: the load never rises with sinkage; a plate curve cannot "
                         "identify k_c, k_phi, n")
    return PlateTest(row.get("record_id") or path.stem, plate_width(width, area), area, z, load,
                     _number(row, "unit_weight_N_m3", str(path), required=False))


def read_shear(path: str | Path, tests: dict) -> ShearTest:
    """A shear test from its CSV file (``shear_displacement_m, shear_stress_Pa``) and tests.csv."""
    path = Path(path)
    row = _entry(tests, path, "shear")
    sigma = _number(row, "normal_stress_Pa", str(path))
    data = read_table(path, SHEAR_COLUMNS)
    j, tau = _axis(path, data, "shear_displacement_m"), data["shear_stress_Pa"]
    if not 0.05 < tau.max() / sigma < 20.0:
        raise ValueError(f"{path}: peak shear_stress_Pa {tau.max():g} is {tau.max() / sigma:.3g}"
                         f" x the normal stress {sigma:g} Pa, outside (0.05, 20); are the units "
                         "Pa (not kPa) in both?")
    if np.argmax(tau) == 0:
        raise ValueError(f"{path}: the shear stress never rises; the curve cannot identify K")
    return ShearTest(row.get("record_id") or path.stem, sigma, j, tau)


# --- soil ------------------------------------------------------------------------------------


def bearing_failure(sinkage: np.ndarray, load: np.ndarray) -> int:
    """Index of the last point of a plate curve before its bearing failure.

    The curve has failed where its local exponent ``d ln W / d ln z`` (n along a Bekker
    curve) first falls below :data:`FAILURE_EXPONENT` or the load drops; the point before
    that segment is the last one kept.
    """
    tangent = np.diff(load) / np.diff(sinkage)
    secant = load[1:] / sinkage[1:]
    flat = np.flatnonzero(tangent < FAILURE_EXPONENT * secant)
    return int(flat[0]) if flat.size else len(load) - 1


@dataclass(frozen=True)
class BekkerFit:
    """Joint Bekker fit over the plates: k_c [N/m^(n+1)], k_phi [N/m^(n+2)], n [-]."""

    k_c: Estimate
    k_phi: Estimate
    n: Estimate
    correlation: np.ndarray  # of (k_c, k_phi, n)
    kept: dict[str, int]  # points kept before bearing failure, per plate
    residual_rms: float  # pressure [Pa]
    residual_max: float  # [Pa]
    max_pressure: float  # largest fitted pressure [Pa]

    def pressure(self, width: float, sinkage) -> np.ndarray:
        """Bekker's pressure [Pa] under a plate of width b at sinkage z (Eq. 10)."""
        return (self.k_c.value / width + self.k_phi.value) * np.asarray(sinkage)**self.n.value


def fit_bekker(plates: list[PlateTest]) -> BekkerFit:
    """k_c, k_phi and n fitted jointly to the plates' pressure up to their bearing failure.

    ``ValueError`` naming k_c and k_phi if the plates have fewer than two widths (then only
    ``k_c / b + k_phi`` is identified).
    """
    from scipy.optimize import least_squares

    widths = sorted({p.width for p in plates})
    if len(widths) < 2:
        raise ValueError("k_c and k_phi are not separable from one plate width "
                         f"({', '.join(f'{w:g} m' for w in widths) or 'no plate'}); give "
                         "plate tests of at least two sizes")
    kept = {p.name: bearing_failure(p.sinkage, p.load) + 1 for p in plates}
    z = np.concatenate([p.sinkage[:kept[p.name]] for p in plates])
    b = np.concatenate([np.full(kept[p.name], p.width) for p in plates])
    pressure = np.concatenate([p.pressure[:kept[p.name]] for p in plates])
    scale = float(np.max(pressure))
    z_ref = float(np.max(z))

    def residuals(x):  # (k_c b_ref, k_phi) in units of the peak pressure at z_ref
        return ((x[0] * widths[0] / b + x[1]) * (z / z_ref)**x[2] - pressure / scale)

    sol = least_squares(residuals, [0.0, 1.0, 1.0], method="lm")
    dof = len(z) - 3
    cov = _covariance(sol.jac, sol.fun, dof)
    # back to SI: k_c = x0 b_ref scale / z_ref^n, k_phi = x1 scale / z_ref^n
    n = sol.x[2]
    factor = scale / z_ref**n
    value = np.array([sol.x[0] * widths[0] * factor, sol.x[1] * factor, n])
    d = np.array([[widths[0] * factor, 0.0, -value[0] * math.log(z_ref)],
                  [0.0, factor, -value[1] * math.log(z_ref)],
                  [0.0, 0.0, 1.0]])
    cov_si = d @ cov @ d.T
    se = np.sqrt(np.diag(cov_si))
    est = _estimates(value, cov_si, dof)
    res = sol.fun * scale
    return BekkerFit(*est, cov_si / np.outer(se, se), kept, float(np.sqrt(np.mean(res**2))),
                     float(np.max(np.abs(res))), scale)


@dataclass(frozen=True)
class ShearFit:
    """Mohr-Coulomb through the peaks, Janosi-Hanamoto K, Wong's peak-residual law."""

    c: Estimate  # cohesion [Pa]
    phi_deg: Estimate  # friction angle [deg]
    K: Estimate  # Janosi-Hanamoto shear deformation modulus [m]
    peaks: np.ndarray  # (normal stress [Pa], peak shear stress [Pa]) per test
    mohr_coulomb_rms: float  # residual of the peaks about the line [Pa]
    janosi_rms: float  # residual of the rising parts, fraction of each test's peak [-]
    peak_drop: float  # largest (peak - last) / peak over the tests [-]
    K_w: Estimate | None  # Wong's displacement at the peak [m], if the curves drop
    K_r: Estimate | None  # Wong's residual / peak stress ratio [-], if the curves drop
    wong_rms: float | None  # residual of the whole curves, fraction of each peak [-]


PEAK_DROP = 0.05  # (peak - last) / peak above which a curve "peaks and drops" [-]


def wong_shear(j, tau_max, K_w, K_r):
    """Wong's peak-residual shear law (Wong 2008, Eq. 2.60): tau_max at j = K_w, tending to
    K_r tau_max as j grows."""
    e = 1.0 - math.exp(-1.0)
    j = np.asarray(j, dtype=float)
    return (tau_max * K_r * (1.0 + (1.0 / (K_r * e) - 1.0) * np.exp(1.0 - j / K_w))
            * (1.0 - np.exp(-j / K_w)))


def fit_shear(tests: list[ShearTest], cohesion: float | None = None) -> ShearFit:
    """c and phi from the peaks; K from the rising parts with each test's peak as tau_max.

    ``cohesion`` [Pa], if given, holds c (a dry sand's 0, say) and fits phi alone.
    ``ValueError`` naming c and phi_deg for fewer than three distinct normal stresses.
    """
    from scipy.optimize import least_squares

    sigmas = sorted({t.normal_stress for t in tests})
    if len(sigmas) < 3:
        raise ValueError("c and phi_deg need shear tests at three or more normal stresses, got "
                         f"{len(sigmas)}")
    peak_at = [int(np.argmax(t.stress)) for t in tests]
    sigma = np.array([t.normal_stress for t in tests])
    peak = np.array([t.stress[i] for t, i in zip(tests, peak_at, strict=True)])
    # Mohr-Coulomb, linear least squares: tau = c + sigma tan(phi)
    if cohesion is None:
        a = np.column_stack([np.ones_like(sigma), sigma])
        coef, *_ = np.linalg.lstsq(a, peak, rcond=None)
        line_res = peak - a @ coef
        dof = len(peak) - 2
        c, tan_phi = _estimates(coef, _covariance(a, line_res, dof), dof)
    else:
        cohesion = check_range("fit_shear", "cohesion", cohesion, 0.0, 1e6)
        a = sigma[:, None]
        coef, *_ = np.linalg.lstsq(a, peak - cohesion, rcond=None)
        line_res = peak - cohesion - a @ coef
        dof = len(peak) - 1
        (tan_phi,) = _estimates(coef, _covariance(a, line_res, dof), dof)
        c = Estimate(cohesion, 0.0, cohesion, cohesion)
        coef = np.array([cohesion, coef[0]])
    to_deg = 180.0 / math.pi / (1.0 + coef[1]**2)  # d phi_deg / d tan(phi)
    phi = Estimate(math.degrees(math.atan(coef[1])), tan_phi.stderr * to_deg,
                   math.degrees(math.atan(tan_phi.low)), math.degrees(math.atan(tan_phi.high)))

    rising = [(t.displacement[:i + 1], t.stress[:i + 1] / t.stress[i])
              for t, i in zip(tests, peak_at, strict=True)]
    j = np.concatenate([r[0] for r in rising])
    frac = np.concatenate([r[1] for r in rising])
    j_ref = float(np.median(j))
    sol = least_squares(lambda x: 1.0 - np.exp(-j / (x[0] * j_ref)) - frac, [0.3],
                        bounds=([1e-6], [1e3]))
    k_dof = len(j) - 1
    (K,) = _estimates(sol.x * j_ref, _covariance(sol.jac * (1 / j_ref), sol.fun, k_dof), k_dof)
    janosi_rms = float(np.sqrt(np.mean(sol.fun**2)))

    drop = max(float((t.stress[i] - t.stress[-1]) / t.stress[i])
               for t, i in zip(tests, peak_at, strict=True))
    K_w = K_r = wong_rms = None
    if drop > PEAK_DROP:  # shared K_w, K_r; each test's tau_max at its peak
        jw = np.concatenate([t.displacement for t in tests])
        fw = np.concatenate([t.stress / t.stress[i] for t, i in zip(tests, peak_at,
                                                                     strict=True)])
        wong = least_squares(lambda x: wong_shear(jw, 1.0, x[0] * j_ref, x[1]) - fw,
                             [1.0, 0.8], bounds=([1e-3, 0.05], [1e3, 1.0]))
        w_dof = len(jw) - 2
        cov = _covariance(wong.jac * np.array([1 / j_ref, 1.0]), wong.fun, w_dof)
        K_w, K_r = _estimates(wong.x * np.array([j_ref, 1.0]), cov, w_dof)
        wong_rms = float(np.sqrt(np.mean(wong.fun**2)))
    return ShearFit(c, phi, K, np.column_stack([sigma, peak]),
                    float(np.sqrt(np.mean(line_res**2))), janosi_rms, drop, K_w, K_r, wong_rms)


@dataclass(frozen=True)
class SoilCalibration:
    """A calibrated soil and the fits behind it."""

    soil: Soil
    bekker: BekkerFit
    shear: ShearFit
    plates: tuple[str, ...]
    shears: tuple[str, ...]
    warnings: tuple[str, ...] = ()

    def report(self) -> dict:
        """The fit as plain data (what the soil file's ``[calibration]`` table holds)."""
        b, s = self.bekker, self.shear
        out = {
            "method": "rover.calibration.calibrate_soil (docs/calibration.md): Bekker joint "
                      "least squares up to bearing failure; Mohr-Coulomb through the peaks; "
                      "Janosi-Hanamoto K on the rising parts; 95 % intervals from Student's t",
            "plates": list(self.plates), "shear_tests": list(self.shears),
            "k_c": b.k_c.as_dict(), "k_phi": b.k_phi.as_dict(), "n": b.n.as_dict(),
            "c": s.c.as_dict(), "phi_deg": s.phi_deg.as_dict(), "K": s.K.as_dict(),
            "bekker_points_kept": dict(b.kept),
            "bekker_residual_rms_Pa": b.residual_rms, "bekker_residual_max_Pa": b.residual_max,
            "bekker_correlation": b.correlation.round(3).tolist(),
            "mohr_coulomb_residual_rms_Pa": s.mohr_coulomb_rms,
            "janosi_residual_rms": s.janosi_rms, "shear_peak_drop": s.peak_drop,
            "normal_stress_range_Pa": [float(s.peaks[:, 0].min()), float(s.peaks[:, 0].max())],
            "warnings": list(self.warnings),
        }
        if s.K_w is not None:
            out |= {"wong_K_w": s.K_w.as_dict(), "wong_K_r": s.K_r.as_dict(),
                    "wong_residual_rms": s.wong_rms}
        return out


def calibrate_soil(plates: list[PlateTest], shears: list[ShearTest], *,
                   density: float | None = None, cohesion: float | None = None,
                   name: str = "calibrated", source: str = "") -> SoilCalibration:
    """A :class:`~rover.params.Soil` from plate and shear tests (see the module docstring).

    ``density`` [kg/m^3] defaults to the mean unit weight of the plate beds / g0; ``ValueError``
    if neither is given. ``cohesion`` [Pa] holds c (see :func:`fit_shear`). A negative
    cohesion, or a fitted value outside the soil's allowed range, is refused with its name.
    """
    if not plates or not shears:
        raise ValueError("calibrate soil needs plate tests (--plate) and shear tests (--shear)")
    bekker = fit_bekker(plates)
    shear = fit_shear(shears, cohesion)
    if density is None:
        weights = [p.unit_weight for p in plates if p.unit_weight is not None]
        if not weights:
            raise ValueError("density: tests.csv gives no unit_weight_N_m3 for the plate beds; "
                             "give the bulk density [kg/m^3]")
        density = float(np.mean(weights)) / G_EARTH
    density = check_range("calibrate_soil", "density", density, 0.0, 1e5, lo_open=True)
    if shear.c.value < 0.0:
        raise ValueError(f"c: the Mohr-Coulomb line through the peaks has a negative cohesion "
                         f"({shear.c.value:.4g} Pa, 95 % interval [{shear.c.low:.4g}, "
                         f"{shear.c.high:.4g}]); hold it, e.g. at 0 Pa (cohesion)")
    try:
        soil = Soil(n=bekker.n.value, k_c=bekker.k_c.value, k_phi=bekker.k_phi.value,
                    c=shear.c.value, phi_deg=shear.phi_deg.value, K=shear.K.value,
                    density=density, name=name, source=source)
    except ValueError as err:
        raise ValueError(f"the fitted soil is not physical: {err}") from None
    return SoilCalibration(soil, bekker, shear, tuple(p.name for p in plates),
                           tuple(t.name for t in shears), tuple(_warnings(bekker, shear)))


def _warnings(bekker: BekkerFit, shear: ShearFit) -> list[str]:
    """What the user of the calibrated soil should know of its range of validity."""
    out = []
    sigma, peak = shear.peaks[np.argsort(shear.peaks[:, 0])].T
    secant = np.degrees(np.arctan(peak / sigma))
    if secant[0] - secant[-1] > 5.0 and shear.c.stderr > 0.0:
        out.append(f"c: the peak envelope is curved (secant friction angle {secant[0]:.0f} deg "
                   f"at {sigma[0]:.4g} Pa, {secant[-1]:.0f} deg at {sigma[-1]:.4g} Pa); the "
                   f"cohesion {shear.c.value:.4g} Pa is the straight line's intercept, an "
                   f"extrapolation below {sigma[0]:.4g} Pa")
    if min(bekker.kept.values()) < 5:
        few = ", ".join(f"{k} ({v})" for k, v in bekker.kept.items() if v < 5)
        out.append(f"k_c: few points before bearing failure on {few}; k_c rests on them")
    return out


def soil_file(calibration: SoilCalibration) -> dict:
    """The soil file's content: ``[soil]`` in the scenario schema and ``[calibration]``."""
    s = calibration.soil
    soil = {k: getattr(s, k) for k in ("n", "k_c", "k_phi", "c", "phi_deg", "K", "density",
                                        "name", "source")}
    return {"soil": soil, "calibration": calibration.report()}


# --- traction --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Bench:
    """Single-unit test-bench data: one row per steady test point."""

    slip: np.ndarray  # axial slip held by the bench, Eq. 3 [-]
    omega: np.ndarray  # screw speed [rad/s]
    load: np.ndarray  # normal load on the unit [N]
    thrust: np.ndarray  # measured axial force in the driving direction [N]
    torque: np.ndarray  # measured drive torque [N m]
    sinkage: np.ndarray | None = None  # measured sinkage [m]

    def __post_init__(self) -> None:
        n = len(self.slip)
        for name in ("omega", "load", "thrust", "torque", "sinkage"):
            value = getattr(self, name)
            if value is not None and len(value) != n:
                raise ValueError(f"Bench.{name} must have {n} rows like slip, got {len(value)}")
        for name, lo, hi in (("slip", 0.0, 0.99), ("omega", 1e-3, 1e3), ("load", 1e-6, 1e9)):
            for v in getattr(self, name):
                check_range("Bench", name, v, lo, hi)


def read_bench(path: str | Path) -> Bench:
    """Bench data from a CSV file (columns :data:`BENCH_COLUMNS`, optionally ``sinkage_m``)."""
    data = read_table(path, BENCH_COLUMNS, (BENCH_SINKAGE,), signed=("thrust_N",))
    try:
        return Bench(data["slip"], data["screw_speed_rad_s"], data["normal_load_N"],
                     data["thrust_N"], data["torque_N_m"], data.get(BENCH_SINKAGE))
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


def bench_response(screw: Screw, soil: Soil, inter: Interaction, gravity: float, slip, omega,
                   load) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What a single-unit bench measures of the consistent model: thrust [N] (axial force
    in the driving direction), drive torque [N m] and sinkage [m], at the vertical balance
    with the unit moving at ``v_x = p omega (1 - s) / 2 pi`` (Eq. 3, 5)."""
    from rover.traction import balanced_wrench  # numba: imported when traction is fitted

    screw = replace(screw, hand="dextral")
    v_ideal = screw.chi * screw.pitch * np.asarray(omega) / (2.0 * np.pi)
    w = balanced_wrench(screw, soil, inter, load, gravity, v_ideal * (1.0 - np.asarray(slip)),
                        0.0, omega, iterations=34)
    return w.fx, -w.mx, w.sinkage


def synthetic_bench(screw: Screw, soil: Soil, inter: Interaction, gravity: float, slip, omega,
                    load, *, noise: float = 0.0, seed: int = 0,
                    sinkage: bool = True) -> Bench:
    """Bench data from the model itself on the grid slip x omega x load, each measured value
    times ``1 + noise N(0, 1)``: to test a calibration, or to see what a planned bench
    programme can identify before it is run."""
    noise = check_range("synthetic_bench", "noise", noise, 0.0, 1.0)
    grid = np.meshgrid(np.asarray(slip, float), np.asarray(omega, float),
                       np.asarray(load, float), indexing="ij")
    s, w, n = (g.ravel() for g in grid)
    rng = np.random.default_rng(seed)
    out = [v * (1.0 + noise * rng.standard_normal(v.shape))
           for v in bench_response(screw, soil, inter, gravity, s, w, n)]
    return Bench(s, w, n, out[0], out[1], out[2] if sinkage else None)


@dataclass(frozen=True)
class TractionCalibration:
    """Fitted interaction coefficients and what the data determines."""

    interaction: Interaction
    estimates: dict[str, Estimate]  # the determined parameters
    undetermined: dict[str, str]  # parameter -> why the data cannot determine it
    correlation: np.ndarray  # of the determined parameters, in the order of ``estimates``
    residual_rms: dict[str, float]  # per measured column, relative to the data [-]
    rows: int

    def report(self) -> dict:
        return {"determined": {k: e.as_dict() for k, e in self.estimates.items()},
                "undetermined": dict(self.undetermined),
                "correlation": self.correlation.round(3).tolist(),
                "residual_rms_relative": dict(self.residual_rms), "rows": self.rows}


def calibrate_traction(bench: Bench, screw: Screw, soil: Soil, start: Interaction,
                       gravity: float = G_EARTH,
                       parameters: tuple[str, ...] = tuple(TRACTION_PARAMETERS)
                       ) -> TractionCalibration:
    """The interaction coefficients that the bench data determines, fitted to it.

    Residuals are relative, ``(model - data) / |prediction|``, the prediction that of a first
    pass relative to the data (a floor of 5 % of the column's RMS keeps points near zero
    thrust finite), and weighted per column by the inverse of the first pass's residual RMS.
    A parameter whose 95 % interval would be wider than its fitted range (or whose column
    of the Jacobian is zero) is declared undetermined: it is held at its value in ``start``
    and the fit repeated without it, one parameter at a time, the least determined first;
    the other estimates are then conditional on the held value.
    """
    from scipy.optimize import least_squares

    for p in parameters:
        if p not in TRACTION_PARAMETERS:
            raise ValueError(f"parameters must be among {', '.join(TRACTION_PARAMETERS)}, "
                             f"got {p!r}")
    columns = {"thrust": bench.thrust, "torque": bench.torque}
    if bench.sinkage is not None:
        columns["sinkage"] = bench.sinkage
    data = np.concatenate(list(columns.values()))
    floor = np.concatenate([np.full(len(v), 0.05 * np.sqrt(np.mean(v**2)))
                            for v in columns.values()])
    m = len(bench.slip)

    def model(values: dict) -> np.ndarray:
        inter = replace(start, **values)
        out = bench_response(screw, soil, inter, gravity, bench.slip, bench.omega, bench.load)
        return np.concatenate(out[:len(columns)])

    def solve(free: list[str], scale: np.ndarray, x0: dict):
        lo = np.array([TRACTION_PARAMETERS[p][0] for p in free])
        hi = np.array([TRACTION_PARAMETERS[p][1] for p in free])
        x = np.clip([x0.get(p, getattr(start, p)) for p in free], lo + 1e-9, hi - 1e-9)
        sol = least_squares(lambda x: scale * (model(dict(zip(free, x, strict=True))) - data),
                            x, bounds=(lo, hi), x_scale=hi - lo, diff_step=1e-5)
        return sol, lo, hi

    # first pass relative to the data; then relative to that fit's prediction (the noise is
    # proportional to the true value, not to the noisy one), per column by its residual RMS
    free = list(parameters)
    sol, _, _ = solve(free, 1.0 / np.maximum(np.abs(data), floor), {})
    first = dict(zip(free, sol.x, strict=True))
    denominator = np.maximum(np.abs(model(first)), floor)
    relative = (model(first) - data) / denominator
    scale = 1.0 / denominator
    for k in range(len(columns)):
        part = slice(k * m, (k + 1) * m)
        scale[part] /= max(float(np.sqrt(np.mean(relative[part]**2))), 1e-12)
    undetermined: dict[str, str] = {}
    while free:
        sol, lo, hi = solve(free, scale, first)
        dof = len(data) - len(free)
        cov = _covariance(sol.jac, sol.fun, dof)
        est = _estimates(sol.x, cov, dof)
        seen = np.linalg.norm(sol.jac, axis=0)
        spread = np.array([(e.high - e.low) / (top - bottom)
                           for e, bottom, top in zip(est, lo, hi, strict=True)])
        spread = np.where(np.isfinite(spread) & (seen > 0.0), spread, np.inf)
        worst = int(np.argmax(spread))
        if spread[worst] <= 1.0:
            break
        name = free.pop(worst)
        undetermined[name] = (
            "the data does not see it (zero sensitivity)" if seen[worst] == 0.0 else
            f"its 95 % interval would span {spread[worst]:.3g} x its range "
            f"[{lo[worst]:g}, {hi[worst]:g}]; held at {getattr(start, name):g}")
    values = dict(zip(free, sol.x, strict=True)) if free else {}
    estimates = dict(zip(free, est, strict=True)) if free else {}
    se = np.array([e.stderr for e in estimates.values()])
    corr = (cov / np.outer(se, se)) if free else np.zeros((0, 0))
    relative = (model(values) - data) / denominator
    rms = {c: float(np.sqrt(np.mean(relative[k * m:(k + 1) * m]**2)))
           for k, c in enumerate(columns)}
    return TractionCalibration(replace(start, **values), estimates, undetermined, corr, rms, m)
