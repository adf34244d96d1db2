"""A plan (:class:`PlanResult`): what the planner returns, saved to and loaded from a plain file."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from planning.dynamics import PlanarRover
from planning.problem import Limits, Weights
from rover.rigid import SIDES

#: Written into every plan file and required on load.
PLAN_FORMAT = "screw-rover plan 1"


@dataclass
class PlanResult:
    """A plan and how it was found; saved to and loaded from JSON or NPZ.

    ``x`` holds the states of :data:`planning.dynamics.STATE_NAMES` at the knots ``t`` (the
    body velocities those of the quasi-steady map), ``u`` the controls (screw accelerations);
    Hermite-Simpson plans also keep the interval midpoints ``x_mid``, ``u_mid``, so that the
    collocation defects can be recomputed from the file alone.
    """

    success: bool  # the solver converged (hard goal, or the fallback when unreachable)
    status: str  # IPOPT's return status of the solve that produced the plan
    goal_reached: bool  # final pose within the scenario's goal tolerance (planning.problem)
    goal: tuple[float, float, float]  # x [m], y [m], yaw [rad]
    start: tuple[float, float, float]  # x [m], y [m], yaw [rad]
    final_pose: tuple[float, float, float]  # x [m], y [m], yaw [rad]
    duration: float  # [s]
    transcription: str
    t: np.ndarray  # (N + 1,) [s]
    x: np.ndarray  # (N + 1, 8)
    u: np.ndarray  # (N + 1, 2) [rad/s^2]
    x_mid: np.ndarray | None  # (N, 8), Hermite-Simpson only
    u_mid: np.ndarray | None  # (N, 2)
    cost: float  # objective without the soft-goal term [m^2 s]
    sinkage_cost: float  # int sum s_i^2 dt [m^2 s]
    limits: Limits
    weights: Weights
    stats: dict = field(default_factory=dict)  # iterations, solve_time [s], attempts, ...
    message: str = ""
    scenario_key: str = ""  # Scenario.physical_key() of the model the plan was made for
    #: Final pose of the plan's screw speeds integrated in the planar dynamics (x [m], y [m],
    #: yaw [rad]), where the planner checked it (planning.nlp.Planner.solve, ``check``).
    reintegrated_pose: tuple[float, float, float] | None = None

    def save(self, path: str | Path) -> None:
        """Write the plan as ``.json`` (plain lists) or ``.npz`` (arrays + JSON metadata),
        whole or not at all (:func:`rover.files.write_atomic`)."""
        import io

        from rover.files import write_atomic

        path = Path(path)
        meta = {k: v for k, v in self._fields().items() if not isinstance(v, np.ndarray)}
        meta["format"] = PLAN_FORMAT
        arrays = {k: v for k, v in self._fields().items() if isinstance(v, np.ndarray)}
        if path.suffix == ".json":
            data = dict(meta, **{k: v.tolist() for k, v in arrays.items()})
            write_atomic(path, json.dumps(data, indent=1) + "\n")
        elif path.suffix == ".npz":
            buffer = io.BytesIO()
            np.savez(buffer, meta=json.dumps(meta), **arrays)
            write_atomic(path, buffer.getvalue())
        else:
            raise ValueError(f"path must end in .json or .npz, got {str(path)!r}")

    @classmethod
    def load(cls, path: str | Path) -> PlanResult:
        """Read a plan written by :meth:`save`; ``ValueError`` naming the file for anything
        that is not a whole plan file of this format (truncated, edited, another file)."""
        import zipfile

        path = Path(path)
        if path.suffix not in (".json", ".npz"):
            raise ValueError(f"path must end in .json or .npz, got {str(path)!r}")
        try:
            if path.suffix == ".json":
                data = json.loads(path.read_text(encoding="utf-8"))
            else:
                import io

                with np.load(io.BytesIO(path.read_bytes()), allow_pickle=False) as z:
                    data = json.loads(str(z["meta"]))
                    data.update({k: z[k] for k in z.files if k != "meta"})
            if not isinstance(data, dict) or data.pop("format", None) != PLAN_FORMAT:
                raise ValueError(f"not a plan of format {PLAN_FORMAT!r}")
            missing = [k for k in cls.__dataclass_fields__ if k not in data
                       and k not in ("x_mid", "u_mid", "stats", "message", "scenario_key",
                                     "reintegrated_pose")]
            if missing:
                raise ValueError(f"missing {', '.join(missing)}")
            for k in ("t", "x", "u", "x_mid", "u_mid"):
                data[k] = None if data.get(k) is None else np.asarray(data[k], dtype=float)
            n = len(data["t"])
            if data["x"].shape != (n, 8) or data["u"].shape[0] != n or n < 2 \
                    or not all(np.isfinite(data[k]).all() for k in ("t", "x", "u")) \
                    or np.any(np.diff(data["t"]) <= 0):
                raise ValueError("t, x and u must be finite, t increasing, x (K, 8)")
            for k in ("goal", "start", "final_pose", "reintegrated_pose"):
                if k == "reintegrated_pose" and data.get(k) is None:
                    continue
                data[k] = tuple(float(v) for v in data[k])
                if len(data[k]) != 3:
                    raise ValueError(f"{k} must be 3 numbers")
            data["limits"] = Limits(**data["limits"])
            data["weights"] = Weights(**data["weights"])
            return cls(**data)
        except FileNotFoundError:
            raise ValueError(f"plan file {str(path)!r}: no such file") from None
        except (ValueError, TypeError, KeyError, OSError, EOFError, zipfile.BadZipFile,
                UnicodeDecodeError) as err:
            raise ValueError(f"plan file {str(path)!r} is not a whole plan: {err}") from None

    def _fields(self) -> dict:
        out = {}
        for k in self.__dataclass_fields__:
            v = getattr(self, k)
            if isinstance(v, (Limits, Weights)):
                v = asdict(v)
            if v is not None or k in ("x_mid", "u_mid"):
                out[k] = v
        return out

    def path_length(self) -> float:
        """Length of the planned path of the body origin in the x-y plane [m]."""
        return float(np.sum(np.linalg.norm(np.diff(self.x[:, :2], axis=0), axis=1)))

    def dense_states(self, model: PlanarRover, dt: float = 0.05) -> tuple:
        """Times (K,) [s] and planar states (8, K) every ``dt`` or less: the screw speeds
        (and the pose) linear between the knots, as the tracker follows them
        (:func:`planning.tvlqr.tvlqr`), the body velocity the quasi-steady map's at those
        speeds. Peaks between the knots, where a screw's speed crosses zero and its slip
        jumps, show up here and not at the knots."""
        t = np.linspace(0.0, self.duration, int(np.ceil(self.duration / dt)) + 1)
        X = np.stack([np.interp(t, self.t, row) for row in self.x.T])
        X[3:6] = model.quasi_steady(X[6], X[7], X[2])
        return t, X

    def summary(self, model: PlanarRover) -> dict:
        """The ``screw-rover plan --json`` object: status, final pose, peak sinkage (over
        :meth:`dense_states`), time.

        ``peak_slip_sinkage_m`` is the steady trench c4 dig of the quasi-steady motion;
        ``peak_sinkage_m`` adds to the bearing sinkage the trench actually dug, which
        follows that target with the lag of the Drake rover's trench state
        (:class:`systems.forces.ScrewSoilForces`: it deepens at (target - e) / trench_time
        and is left behind at e (|v_x| / b + |v_y| / 2 r)), so that a spike of slip where a
        screw's speed crosses zero digs as deep as it has time to.
        """
        t, states = self.dense_states(model)
        out = model.units(states)
        tau = model.scenario.interaction.trench_time
        b, r = model.layout.screw_length, model.tip_radius
        trench = []
        for k in range(len(SIDES)):
            target = np.asarray(out.slip_sinkage[k])
            refill = np.abs(out.v_x[k]) / b + np.abs(out.v_y[k]) / (2 * r)
            e = np.zeros_like(target)
            for i in range(1, len(t)):  # implicit Euler, the steps of dense_states
                h = t[i] - t[i - 1]
                deeper = (e[i - 1] + h * target[i] / tau) / (1 + h / tau + h * refill[i])
                e[i] = deeper if deeper > e[i - 1] else e[i - 1] / (1 + h * refill[i])
            trench.append(e)
        bearing = [np.asarray(out.sinkage[k]) - np.asarray(out.slip_sinkage[k])
                   for k in range(len(SIDES))]
        return {
            "status": {"solver": self.status, "goal_reached": self.goal_reached,
                       "message": self.message},
            "final_pose": _pose_json(self.final_pose),
            "reintegrated_pose": (None if self.reintegrated_pose is None
                                  else _pose_json(self.reintegrated_pose)),
            "peak_sinkage_m": {side: float(np.max(bearing[k] + trench[k]))
                               for k, side in enumerate(SIDES)},
            "peak_slip_sinkage_m": {side: float(np.max(out.slip_sinkage[k]))
                                    for k, side in enumerate(SIDES)},
            "sinkage_cost_m2s": self.sinkage_cost,
            "duration_s": self.duration,
            "solve_time_s": self.stats.get("solve_time", float("nan")),
            "iterations": self.stats.get("iterations", -1),
        }


def _pose_json(pose) -> dict:
    """A pose (x [m], y [m], yaw [rad]) as the --json outputs give it, yaw in degrees."""
    x, y, yaw = pose
    return {"x": x, "y": y, "yaw_deg": math.degrees(yaw)}
