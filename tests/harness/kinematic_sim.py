"""A kinematic multi-boat simulation for the formation tests (not the product's
simulator): unicycle boats with speed, acceleration and turn-rate limits, or
holonomic points. World positions (NED) exist only here, to produce each
boat's body-frame measurements of the others and to score the result; the
controllers see nothing else.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from onboard.formation.controller import FormationController
from onboard.formation.gain_design import GainDesign
from onboard.formation.metrics import SeparationTracker, formation_error
from onboard.formation.params import ControlParams, agent_gains


@dataclass(frozen=True)
class UnicycleLimits:
    max_speed_mps: float = 1.5
    max_accel_mps2: float = 0.5
    max_turn_rate_radps: float = 0.8
    heading_gain_per_s: float = 1.5     # the heading controller: rate = k * error, clipped


@dataclass
class SimResult:
    times_s: np.ndarray                 # (T,)
    positions_ne: np.ndarray            # (T, n, 2)
    headings_rad: np.ndarray            # (T, n)
    e_f_m: np.ndarray                   # (T,)
    per_agent_m: np.ndarray             # (T, n)
    min_separation_m: float
    collisions: int
    modes: dict[str, int] = field(default_factory=dict)


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def random_start(n: int, rng: np.random.Generator, box_m: float = 40.0,
                 min_separation_m: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, 2) NE uniformly in a box, at least min_separation_m apart; headings."""
    points: list[np.ndarray] = []
    while len(points) < n:
        p = rng.uniform(-box_m / 2, box_m / 2, size=2)
        if all(np.hypot(*(p - q)) >= min_separation_m for q in points):
            points.append(p)
    return np.array(points), rng.uniform(-np.pi, np.pi, size=n)


def body_measurements(positions_ne: np.ndarray, frame_heading_rad: np.ndarray) -> np.ndarray:
    """(n, n, 2): [i, j] = boat j's position in boat i's body frame (x fwd, y stbd)."""
    d = positions_ne[None, :, :] - positions_ne[:, None, :]          # p_j - p_i, NE
    c = np.cos(frame_heading_rad)[:, None]
    s = np.sin(frame_heading_rad)[:, None]
    x = d[..., 0] * c + d[..., 1] * s
    y = -d[..., 0] * s + d[..., 1] * c
    return np.stack([x, y], axis=-1)


def simulate(design: GainDesign, params: ControlParams, positions_ne: np.ndarray,
             headings_rad: np.ndarray, duration_s: float, dt_s: float = 0.1,
             limits: UnicycleLimits = UnicycleLimits(), holonomic: bool = False,
             heading_bias_rad: np.ndarray | None = None,
             sensor_range_m: float = math.inf,
             drop: Callable[[int, int, int], bool] | None = None,
             hull_radius_m: float = 0.5,
             stop_after_converged_s: float | None = None,
             stop_tolerance_m: float = 0.05) -> SimResult:
    """Run the swarm. holonomic: points that move along the controller's desired velocity
    in their own (arbitrarily rotated, fixed) frame `headings_rad`. Otherwise unicycles
    whose heading controller works on a compass reading heading + heading_bias_rad.
    drop(step, i, j) -> True hides boat j from boat i at that step."""
    shape = design.shape
    n = shape.n
    ids = shape.ids
    controllers = [FormationController(agent_gains(design, b), params) for b in ids]
    pos = np.array(positions_ne, dtype=float).copy()
    psi = np.array(headings_rad, dtype=float).copy()
    bias = np.zeros(n) if heading_bias_rad is None else np.asarray(heading_bias_rad, float)
    speed = np.zeros(n)
    steps = int(round(duration_s / dt_s))
    times, traj, heads, e_f, per_agent = [], [], [], [], []
    tracker = SeparationTracker(hull_radius_m)
    modes: dict[str, int] = {}
    below_since = None
    for k in range(steps + 1):
        t = k * dt_s
        err = formation_error(pos, shape)
        tracker.update(pos)
        times.append(t)
        traj.append(pos.copy())
        heads.append(psi.copy())
        e_f.append(err.e_f_m)
        per_agent.append(err.per_agent_m)
        if stop_after_converged_s is not None:
            if err.e_f_m < stop_tolerance_m:
                below_since = t if below_since is None else below_since
                if t - below_since >= stop_after_converged_s:
                    break
            else:
                below_since = None
        if k == steps:
            break
        meas = body_measurements(pos, psi)
        dist = np.hypot(meas[..., 0], meas[..., 1])
        velocity_ne = np.zeros((n, 2))
        for i in range(n):
            obs = {}
            for j in range(n):
                if j == i or dist[i, j] > sensor_range_m or (drop is not None and drop(k, i, j)):
                    continue
                obs[ids[j]] = (float(meas[i, j, 0]), float(meas[i, j, 1]))
            cmd = controllers[i].step(obs, t)
            modes[cmd.mode] = modes.get(cmd.mode, 0) + 1
            if holonomic:
                vx, vy = cmd.velocity_body if cmd.mode not in ("hold", "no_neighbours") else (0, 0)
                c, s = math.cos(psi[i]), math.sin(psi[i])
                velocity_ne[i] = (vx * c - vy * s, vx * s + vy * c)
                continue
            compass = psi[i] + bias[i]
            target = compass + cmd.heading_rel_rad            # what the heading loop is given
            error = float(wrap(target - compass))
            rate = float(np.clip(limits.heading_gain_per_s * error, -limits.max_turn_rate_radps,
                                 limits.max_turn_rate_radps))
            dv = float(np.clip(min(cmd.speed_mps, limits.max_speed_mps) - speed[i],
                               -limits.max_accel_mps2 * dt_s, limits.max_accel_mps2 * dt_s))
            mid = psi[i] + 0.5 * rate * dt_s
            speed[i] += dv
            psi[i] = float(wrap(psi[i] + rate * dt_s))
            velocity_ne[i] = (speed[i] * math.cos(mid), speed[i] * math.sin(mid))
        pos = pos + velocity_ne * dt_s
    return SimResult(np.array(times), np.array(traj), np.array(heads), np.array(e_f),
                     np.array(per_agent), tracker.min_separation_m, tracker.collisions, modes)
