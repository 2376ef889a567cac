"""Calibrate a simulated boat the way a field crew calibrates a real one, for the
formation mission's open-loop speed (no GPS on the job, so the boat must know its
hull beforehand):

1. Steady runs: straight ahead (and astern) at a series of fixed throttles in calm
   water, each until the speed has settled; the (speed, throttle) pairs are the
   feed-forward map `control.speed.feedforward` (on the water: GPS speed, averaged
   over a steady stretch, both directions of a line to cancel current).
2. Coast-down: from speed, throttle cut; the deceleration against speed, fitted by
   least squares to du/dt = -(c1 u + c2 u|u|), gives the surge drag per unit mass
   `mission.formation.control.surge_drag_linear_per_s` (c1) and
   `surge_drag_quadratic_per_m` (c2) of the mission's surge model
   (onboard/control/speed.py SurgeModel).
3. Start from rest: a throttle step; the first seconds of speed against the surge
   model's prediction give the thrusters' spin-up lag `thrust_lag_s` (the one value
   of a first-order lag that predicts them best).

Here the "water" is the simulator's hull (hil_sim/boats/<model>.yaml, calm, no
wind) and the throttle goes through the emulated autopilot's motor output
(hil_sim/autopilot/mixer.py with the bay's parameter file), so the figures are
what the boat process's throttle really gets. The formation scenarios carry the
result in their boat_config; tests/onboard/formation/test_bay_calibration.py re-measures
and checks them.

    python -m tools.calibrate_bay [MODEL]     # prints the YAML to paste
"""
from __future__ import annotations

import sys

import numpy as np

from hil_sim.autopilot.mixer import scaled_throttle, skid_steer_mix
from hil_sim.autopilot.params import ParamTable, default_params_path
from hil_sim.physics.hull import BoatModel, load_boat_model
from hil_sim.physics.vessel import Vessel

# Throttles of the steady runs: denser near zero, where thrust ~ throttle^2 bends the map.
THROTTLES = (-1.0, -0.8, -0.6, -0.4, -0.3, -0.2, -0.15, -0.1, -0.05,
             0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.6, 0.8, 1.0)
DT_S = 0.02                   # the simulator's physics step
SETTLE_TOL_MPS = 1e-5         # speed change over one second that counts as settled
MAX_RUN_S = 300.0
COAST_FROM_MPS = 1.5
COAST_DOWN_TO_MPS = 0.02


def thruster_commands(model: BoatModel, throttle: float, params: ParamTable) -> list[float]:
    """Straight running: the autopilot's skid-steer mix and throttle scaling of a
    throttle (steering 0), per thruster in the model's order (servo 1 left, 3 right)."""
    left, right = skid_steer_mix(0.0, 100.0 * throttle, params.get("MOT_STR_THR_MIX"))
    thr_min, expo = params.get("MOT_THR_MIN"), params.get("MOT_THST_EXPO")
    out = []
    for spec, side in zip(model.thrusters, (left, right)):
        out.append(scaled_throttle(100.0 * side, thr_min, expo) / 100.0)
    return out


def steady_speed_mps(model: BoatModel, throttle: float, params: ParamTable) -> float:
    vessel = Vessel(model)
    commands = thruster_commands(model, throttle, params)
    per_second = int(round(1.0 / DT_S))
    t, last = 0.0, None
    for k in range(int(MAX_RUN_S / DT_S)):
        vessel.step(DT_S, commands, None, t)
        t += DT_S
        if (k + 1) % per_second == 0:
            if last is not None and abs(vessel.surge_mps - last) < SETTLE_TOL_MPS:
                break
            last = vessel.surge_mps
    return vessel.surge_mps


def coast_down(model: BoatModel) -> tuple[np.ndarray, np.ndarray]:
    """(speed, deceleration) samples of a coast-down from COAST_FROM_MPS, thrust off."""
    vessel = Vessel(model, surge_mps=COAST_FROM_MPS)
    speeds, accels = [], []
    t = 0.0
    while vessel.surge_mps > COAST_DOWN_TO_MPS:
        u0 = vessel.surge_mps
        vessel.step(DT_S, [0.0] * len(model.thrusters), None, t)
        t += DT_S
        speeds.append(0.5 * (u0 + vessel.surge_mps))
        accels.append((vessel.surge_mps - u0) / DT_S)
    return np.array(speeds), np.array(accels)


def fit_surge_drag(speeds: np.ndarray, accels: np.ndarray) -> tuple[float, float]:
    """Least squares of -du/dt = c1 u + c2 u|u|."""
    design = np.column_stack([speeds, speeds * np.abs(speeds)])
    (c1, c2), *_ = np.linalg.lstsq(design, -accels, rcond=None)
    return float(c1), float(c2)


def start_from_rest(model: BoatModel, throttle: float, params: ParamTable,
                    duration_s: float = 3.0) -> np.ndarray:
    """The hull's speed every 0.1 s after a throttle step from rest."""
    vessel = Vessel(model)
    commands = thruster_commands(model, throttle, params)
    out, t = [], 0.0
    for _ in range(int(round(duration_s / 0.1))):
        for _ in range(int(round(0.1 / DT_S))):
            vessel.step(DT_S, commands, None, t)
            t += DT_S
        out.append(vessel.surge_mps)
    return np.array(out)


def fit_thrust_lag(measured: np.ndarray, steady_mps: float, c1: float, c2: float) -> float:
    """The first-order thrust lag (s, to 5 ms) with which the surge model, asked for the
    step's steady speed, predicts the measured start best (least squares)."""
    from onboard.control.speed import SurgeModel

    def error(lag: float) -> float:
        model = SurgeModel(c1, c2, 0.0, 10.0, lag)
        predicted = []
        for _ in measured:
            model.advance(steady_mps, 0.1)
            predicted.append(model.speed_mps)
        return float(np.sum((np.array(predicted) - measured) ** 2))

    lags = np.arange(0.0, 0.6, 0.005)
    return float(lags[int(np.argmin([error(lag) for lag in lags]))])


def calibrate(model_name: str = "bay") -> dict:
    model = load_boat_model(model_name)
    params = ParamTable()
    params.load_file(default_params_path())
    points = [(steady_speed_mps(model, t, params), t) for t in THROTTLES]
    points.append((0.0, 0.0))
    points.sort()
    c1, c2 = fit_surge_drag(*coast_down(model))
    step = 0.4
    lag = fit_thrust_lag(start_from_rest(model, step, params), steady_speed_mps(model, step, params),
                         c1, c2)
    return {
        "feedforward": [[round(v, 3), t] for v, t in points],
        "surge_drag_linear_per_s": round(c1, 4),
        "surge_drag_quadratic_per_m": round(c2, 4),
        "thrust_lag_s": round(lag, 3),
    }


def main(argv: list[str]) -> int:
    result = calibrate(argv[0] if argv else "bay")
    ff = ", ".join(f"[{v:g}, {t:g}]" for v, t in result["feedforward"])
    print("control:\n  speed:\n    throttle_min: -1.0\n"
          f"    feedforward: [{ff}]\n"
          "mission:\n  formation:\n    control:\n"
          f"      surge_drag_linear_per_s: {result['surge_drag_linear_per_s']}\n"
          f"      surge_drag_quadratic_per_m: {result['surge_drag_quadratic_per_m']}\n"
          f"      thrust_lag_s: {result['thrust_lag_s']}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
