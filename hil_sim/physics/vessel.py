"""One boat on the water: state, fixed-step RK4 integration, truth output.

`Vessel.step` advances the 3-DOF model (dynamics.py) and the shaft speeds of its
thrusters by one step. Within a step the environment loads (wind, waves) and the
world-frame current at the boat are held at their values at the start of the
step; the current is rotated into body axes at every RK4 stage. The shaft
speeds follow their exact first-order solution, so the thrust at each RK4 stage
is the thrust at that stage's time.
"""
from __future__ import annotations

import math
from typing import Sequence

from hil_sim.physics.dynamics import HullCoefficients, derivative
from hil_sim.physics.environment import BoundEnvironment, Environment
from hil_sim.physics.hull import BoatModel
from hil_sim.physics.thrusters import shaft_setpoint_rev_s, step_pod_angle_rad
from hil_sim.truth import VehicleTruth
from onboard.angles import wrap_pi

TWO_PI = 2.0 * math.pi


class Vessel:
    """State eta = (north_m, east_m, heading_rad), nu = (surge, sway, yaw rate)
    over ground in body axes, and one shaft speed (rev/s) per thruster."""

    def __init__(self, model: BoatModel, north_m: float = 0.0, east_m: float = 0.0,
                 heading_rad: float = 0.0, surge_mps: float = 0.0, sway_mps: float = 0.0,
                 yaw_rate_radps: float = 0.0, rev_s: Sequence[float] | None = None,
                 pod_angles_rad: Sequence[float] | None = None) -> None:
        self.model = model
        self._c = HullCoefficients(model.hull)
        self.north_m = float(north_m)
        self.east_m = float(east_m)
        self.heading_rad = wrap_pi(float(heading_rad))
        self.surge_mps = float(surge_mps)
        self.sway_mps = float(sway_mps)
        self.yaw_rate_radps = float(yaw_rate_radps)
        n = len(model.thrusters)
        self._rev = [0.0] * n if rev_s is None else [float(x) for x in rev_s]
        self._pod = [0.0] * n if pod_angles_rad is None else [float(x) for x in pod_angles_rad]
        if len(self._rev) != n or len(self._pod) != n:
            raise ValueError(f"Vessel: {model.name} has {n} thrusters; rev_s/pod_angles_rad "
                             f"must have {n} entries")
        # per-thruster constants for the hot loop
        self._thr = [(s.x_m, s.y_m, s.k_fwd, s.k_rev, s.time_constant_s, s.mount_angle_rad)
                     for s in model.thrusters]
        self._any_pod = any(s.steerable for s in model.thrusters)
        self._decay_dt = None
        self._decay: list[tuple[float, float]] = []
        self._bound: BoundEnvironment | None = None
        self._bound_env: Environment | None = None
        self._thrust = [0.0] * n
        self.accel_body_x_mps2 = 0.0
        self.accel_body_y_mps2 = 0.0
        self.env_force_body = (0.0, 0.0, 0.0)   # wind + waves held over the last step
        self.thruster_force_body = (0.0, 0.0, 0.0)  # at the end of the last step

    # --- read-outs -----------------------------------------------------------------
    @property
    def thruster_rev_s(self) -> tuple[float, ...]:
        return tuple(self._rev)

    @property
    def thrust_n(self) -> tuple[float, ...]:
        """Thrust of each thruster (N) at the current shaft speeds."""
        out = []
        for (_, _, kf, kr, _, _), n in zip(self._thr, self._rev):
            out.append((kf if n >= 0.0 else kr) * n * abs(n))
        return tuple(out)

    @property
    def pod_angles_rad(self) -> tuple[float, ...]:
        return tuple(self._pod)

    @property
    def eta(self) -> tuple[float, float, float]:
        return self.north_m, self.east_m, self.heading_rad

    @property
    def nu(self) -> tuple[float, float, float]:
        return self.surge_mps, self.sway_mps, self.yaw_rate_radps

    def truth(self, t_s: float) -> VehicleTruth:
        psi = self.heading_rad
        cp, sp = math.cos(psi), math.sin(psi)
        u, v = self.surge_mps, self.sway_mps
        return VehicleTruth(
            time_s=float(t_s), north_m=self.north_m, east_m=self.east_m, heading_rad=psi,
            surge_mps=u, sway_mps=v, yaw_rate_radps=self.yaw_rate_radps,
            vel_north_mps=u * cp - v * sp, vel_east_mps=u * sp + v * cp,
            accel_body_x_mps2=self.accel_body_x_mps2, accel_body_y_mps2=self.accel_body_y_mps2)

    # --- integration ---------------------------------------------------------------
    def _decays(self, dt_s: float) -> list[tuple[float, float]]:
        if dt_s != self._decay_dt:
            out = []
            for (_, _, _, _, tau, _) in self._thr:
                if tau <= 0.0:
                    out.append((0.0, 0.0))
                else:
                    out.append((math.exp(-0.5 * dt_s / tau), math.exp(-dt_s / tau)))
            self._decay = out
            self._decay_dt = dt_s
        return self._decay

    def step(self, dt_s: float, thruster_commands: Sequence[float], env: Environment | None = None,
             t_s: float = 0.0, pod_angles_rad: Sequence[float] | None = None,
             gust_ned_mps: tuple[float, float] | None = None) -> None:
        """Advance from t_s to t_s + dt_s with one RK4 step.

        thruster_commands: one normalized command in [-1, 1] per thruster, in the
        order of model.thrusters (clipped; NaN counts as 0). pod_angles_rad:
        commanded deflection of steerable pods (ignored for fixed thrusters).
        env: None means still water and no wind. gust_ned_mps: air velocity
        (north, east) this hull alone feels on top of env's wind (a gust fault).
        """
        thr = self._thr
        specs = self.model.thrusters
        nthr = len(thr)
        if len(thruster_commands) != nthr:
            raise ValueError(f"Vessel.step: {self.model.name} has {nthr} thrusters, got "
                             f"{len(thruster_commands)} commands")
        if not dt_s > 0.0:
            raise ValueError(f"Vessel.step: dt_s must be > 0, got {dt_s}")
        # pods: slew toward the command (rate-limited), then hold that angle over the step
        if self._any_pod and pod_angles_rad is not None:
            if len(pod_angles_rad) != nthr:
                raise ValueError(f"Vessel.step: expected {nthr} pod angles, got {len(pod_angles_rad)}")
            for i, spec in enumerate(specs):
                self._pod[i] = step_pod_angle_rad(spec, self._pod[i], float(pod_angles_rad[i]), dt_s)
        # thrust at the RK4 stage times 0, dt/2, dt from the exact shaft response
        decays = self._decays(dt_s)
        x0 = y0 = n0 = xh = yh = nh = x1 = y1 = n1 = 0.0
        rev = self._rev
        for i in range(nthr):
            x, y, kf, kr, tau, mount = thr[i]
            target = shaft_setpoint_rev_s(specs[i], thruster_commands[i])
            r0 = rev[i]
            dh, d1 = decays[i]
            rh = target + (r0 - target) * dh
            r1 = target + (r0 - target) * d1
            t0 = (kf if r0 >= 0.0 else kr) * r0 * abs(r0)
            th = (kf if rh >= 0.0 else kr) * rh * abs(rh)
            t1 = (kf if r1 >= 0.0 else kr) * r1 * abs(r1)
            rev[i] = r1
            self._thrust[i] = t1
            angle = mount + self._pod[i]
            if angle == 0.0:
                x0 += t0
                xh += th
                x1 += t1
                n0 -= y * t0
                nh -= y * th
                n1 -= y * t1
            else:
                ca, sa = math.cos(angle), math.sin(angle)
                lever = x * sa - y * ca
                x0 += t0 * ca
                y0 += t0 * sa
                n0 += t0 * lever
                xh += th * ca
                yh += th * sa
                nh += th * lever
                x1 += t1 * ca
                y1 += t1 * sa
                n1 += t1 * lever
        self.thruster_force_body = (x1, y1, n1)
        pn, pe, psi = self.north_m, self.east_m, self.heading_rad
        u, v, r = self.surge_mps, self.sway_mps, self.yaw_rate_radps
        # environment, held over the step
        if env is not None:
            if env is not self._bound_env:
                self._bound = env.bind(self.model.hull)
                self._bound_env = env
            bound = self._bound
            ex, ey, en = bound.forces(t_s, pn, pe, psi, u, v, gust_ned_mps)
            cn, ce, grad = bound.current(pn, pe)
        else:
            ex = ey = en = 0.0
            cn = ce = 0.0
            grad = None
        self.env_force_body = (ex, ey, en)
        c = self._c
        h = dt_s
        h2 = 0.5 * dt_s
        k1 = derivative(c, psi, u, v, r, cn, ce, grad, x0 + ex, y0 + ey, n0 + en)
        k2 = derivative(c, psi + h2 * k1[2], u + h2 * k1[3], v + h2 * k1[4], r + h2 * k1[5],
                        cn, ce, grad, xh + ex, yh + ey, nh + en)
        k3 = derivative(c, psi + h2 * k2[2], u + h2 * k2[3], v + h2 * k2[4], r + h2 * k2[5],
                        cn, ce, grad, xh + ex, yh + ey, nh + en)
        k4 = derivative(c, psi + h * k3[2], u + h * k3[3], v + h * k3[4], r + h * k3[5],
                        cn, ce, grad, x1 + ex, y1 + ey, n1 + en)
        w = dt_s / 6.0
        self.north_m = pn + w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        self.east_m = pe + w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        psi_new = psi + w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        du = w * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        dv = w * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
        dr = w * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
        u1, v1, r1 = u + du, v + dv, r + dr
        # kinematic acceleration of the body origin in body axes, averaged over
        # the step: nu_dot + omega x v (what an ideal IMU at CO reads, minus gravity)
        r_mid = 0.5 * (r + r1)
        self.accel_body_x_mps2 = du / dt_s - r_mid * 0.5 * (v + v1)
        self.accel_body_y_mps2 = dv / dt_s + r_mid * 0.5 * (u + u1)
        self.heading_rad = wrap_pi(psi_new)
        self.surge_mps, self.sway_mps, self.yaw_rate_radps = u1, v1, r1
