"""Water and weather: current field, wind with gusts, first-order wave loads.

Conventions (world = local NED, angles in config are degrees from north,
clockwise; radians inside):
- current: the direction the water flows TOWARDS (oceanographic convention);
- wind: the direction it blows FROM (meteorological convention);
- waves: the direction they come FROM (like the wind that raised them).

Everything random is drawn from numpy Generators seeded by `seed`, in fixed-size
blocks, so a run depends only on the seed and the simulated times queried, never
on wall clock or query order. See docs/physics.md for the models and references.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping, Sequence

import numpy as np

from hil_sim.physics.hull import HullModel
from onboard.angles import wrap_pi

GRAVITY_MPS2 = 9.80665


class EnvironmentConfigError(ValueError):
    """An environment description has a missing, unknown or impossible field."""


@dataclass(frozen=True, slots=True)
class EddyConfig:
    """A Gaussian (divergence-free) vortex: tangential speed peaks at radius_m
    with peak_speed_mps; positive turns clockwise seen from above (N up, E right)."""

    north_m: float
    east_m: float
    radius_m: float
    peak_speed_mps: float


@dataclass(frozen=True, slots=True)
class EnvironmentConfig:
    # current: uniform part
    current_speed_mps: float = 0.0
    current_towards_deg: float = 0.0
    # current: linear shear across the flow. The along-flow speed grows by
    # current_shear_1ps per metre to the RIGHT of the flow direction, measured
    # from the line through current_shear_origin_ned_m along the flow.
    current_shear_1ps: float = 0.0
    current_shear_origin_ned_m: tuple[float, float] = (0.0, 0.0)
    eddies: tuple[EddyConfig, ...] = ()
    # wind: mean + first-order Gauss-Markov gusts
    wind_speed_mps: float = 0.0
    wind_from_deg: float = 0.0
    gust_std_mps: float = 0.0
    gust_time_constant_s: float = 5.0
    gust_direction_std_deg: float = 0.0
    gust_step_s: float = 0.02          # grid on which the gust process advances
    air_density_kgpm3: float = 1.225
    # waves: long-crested JONSWAP sea (gamma = 1 gives Pierson-Moskowitz)
    wave_hs_m: float = 0.0
    wave_tp_s: float = 3.0
    wave_from_deg: float = 0.0
    wave_gamma: float = 3.3
    wave_components: int = 20
    wave_min_freq_factor: float = 0.5  # components span [min, max] x omega_peak
    wave_max_freq_factor: float = 3.0


def environment_config_from_mapping(data: Mapping[str, Any] | None,
                                    where: str = "environment") -> EnvironmentConfig:
    """Validate a mapping (e.g. a scenario's `environment:` section). Errors
    name the key and what was expected."""
    if data is None:
        return EnvironmentConfig()
    if not isinstance(data, Mapping):
        raise EnvironmentConfigError(f"{where}: expected a mapping, got {data!r}")
    names = {f.name: f for f in fields(EnvironmentConfig)}
    values: dict[str, Any] = {}
    for key, raw in data.items():
        if key not in names:
            raise EnvironmentConfigError(
                f"{where}: unknown key '{key}' (expected one of: {', '.join(sorted(names))})")
        if key == "eddies":
            values[key] = tuple(_eddy(e, f"{where}.eddies[{i}]") for i, e in enumerate(raw or ()))
        elif key == "current_shear_origin_ned_m":
            if not isinstance(raw, (list, tuple)) or len(raw) != 2:
                raise EnvironmentConfigError(f"{where}.{key}: expected [north_m, east_m]")
            values[key] = (_num(raw[0], f"{where}.{key}[0]"), _num(raw[1], f"{where}.{key}[1]"))
        elif key == "wave_components":
            if isinstance(raw, bool) or not isinstance(raw, int) or not 1 <= raw <= 500:
                raise EnvironmentConfigError(f"{where}.{key}: expected an integer 1..500, got {raw!r}")
            values[key] = raw
        else:
            values[key] = _num(raw, f"{where}.{key}")
    cfg = EnvironmentConfig(**values)
    validate_environment_config(cfg, where)
    return cfg


def _num(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise EnvironmentConfigError(f"{key}: expected a finite number, got {value!r}")
    return float(value)


def _eddy(raw: Any, where: str) -> EddyConfig:
    keys = {"north_m", "east_m", "radius_m", "peak_speed_mps"}
    if not isinstance(raw, Mapping) or set(raw) != keys:
        raise EnvironmentConfigError(f"{where}: expected a mapping with exactly {sorted(keys)}")
    return EddyConfig(**{k: _num(raw[k], f"{where}.{k}") for k in keys})


def validate_environment_config(cfg: EnvironmentConfig, where: str = "environment") -> None:
    nonneg = ("current_speed_mps", "wind_speed_mps", "gust_std_mps", "gust_direction_std_deg",
              "wave_hs_m")
    for key in nonneg:
        if getattr(cfg, key) < 0.0:
            raise EnvironmentConfigError(f"{where}.{key}: expected >= 0, got {getattr(cfg, key)}")
    for key in ("gust_time_constant_s", "gust_step_s", "air_density_kgpm3", "wave_tp_s"):
        if getattr(cfg, key) <= 0.0:
            raise EnvironmentConfigError(f"{where}.{key}: expected > 0, got {getattr(cfg, key)}")
    if cfg.wave_gamma < 1.0:
        raise EnvironmentConfigError(f"{where}.wave_gamma: expected >= 1 (1 = Pierson-Moskowitz)")
    if not 0.0 < cfg.wave_min_freq_factor < cfg.wave_max_freq_factor:
        raise EnvironmentConfigError(f"{where}.wave_min_freq_factor/wave_max_freq_factor: "
                                     f"expected 0 < min < max")
    for i, eddy in enumerate(cfg.eddies):
        if eddy.radius_m <= 0.0:
            raise EnvironmentConfigError(f"{where}.eddies[{i}].radius_m: expected > 0")


# --- wave spectrum ---------------------------------------------------------------

def jonswap_spectrum(omega_radps: np.ndarray, hs_m: float, tp_s: float, gamma: float = 3.3) -> np.ndarray:
    """One-sided JONSWAP wave spectrum S(omega) in m^2 s/rad (DNV-RP-C205 (2010)
    sec. 3.5.5, also Fossen 2021 sec. 10.2): the Pierson-Moskowitz shape times the
    peak enhancement gamma^exp(-(w - wp)^2 / (2 sigma^2 wp^2)), normalised by
    A_gamma = 1 - 0.287 ln(gamma); gamma = 1 is Pierson-Moskowitz."""
    w = np.asarray(omega_radps, dtype=float)
    wp = 2.0 * math.pi / tp_s
    s_pm = (5.0 / 16.0) * hs_m ** 2 * wp ** 4 * w ** -5 * np.exp(-1.25 * (w / wp) ** -4)
    sigma = np.where(w <= wp, 0.07, 0.09)
    peak = gamma ** np.exp(-0.5 * ((w - wp) / (sigma * wp)) ** 2)
    return (1.0 - 0.287 * math.log(gamma)) * s_pm * peak


class Environment:
    """Seeded, deterministic environment shared by all boats of a run."""

    def __init__(self, config: EnvironmentConfig | None = None, seed: int = 0) -> None:
        self.config = config if config is not None else EnvironmentConfig()
        validate_environment_config(self.config)
        self.seed = int(seed)
        cfg = self.config
        streams = np.random.SeedSequence(self.seed).spawn(3)
        self._wave_rng = np.random.Generator(np.random.PCG64(streams[0]))
        self._gust_seed = streams[1]
        self._gust_dir_seed = streams[2]
        # current
        d = math.radians(cfg.current_towards_deg)
        self._cur_dir_n = math.cos(d)
        self._cur_dir_e = math.sin(d)
        self._cur_n = cfg.current_speed_mps * self._cur_dir_n
        self._cur_e = cfg.current_speed_mps * self._cur_dir_e
        self.current_is_uniform = cfg.current_shear_1ps == 0.0 and not cfg.eddies
        # wind: direction the air moves TOWARDS, for the relative-wind triangle
        self._wind_towards_rad = math.radians(cfg.wind_from_deg) + math.pi
        self._gust = _GaussMarkov(cfg.gust_std_mps, cfg.gust_time_constant_s, cfg.gust_step_s,
                                  self._gust_seed)
        self._gust_dir = _GaussMarkov(math.radians(cfg.gust_direction_std_deg),
                                      cfg.gust_time_constant_s, cfg.gust_step_s, self._gust_dir_seed)
        self._build_waves()

    # --- current -----------------------------------------------------------------
    def current_ned(self, north_m: float, east_m: float) -> tuple[float, float]:
        """Current velocity (north_mps, east_mps) at a point."""
        if self.current_is_uniform:
            return self._cur_n, self._cur_e
        out = self.current_ned_and_gradient(north_m, east_m)
        return out[0], out[1]

    def current_ned_and_gradient(self, north_m: float, east_m: float
                                 ) -> tuple[float, float, float, float, float, float]:
        """(v_n, v_e, dv_n/dN, dv_n/dE, dv_e/dN, dv_e/dE) at a point (NED, SI)."""
        cfg = self.config
        vn, ve = self._cur_n, self._cur_e
        gnn = gne = gen = gee = 0.0
        if cfg.current_shear_1ps != 0.0:
            dn = north_m - cfg.current_shear_origin_ned_m[0]
            de = east_m - cfg.current_shear_origin_ned_m[1]
            # signed distance to the right of the flow direction (unit vector (cn, ce))
            cn, ce = self._cur_dir_n, self._cur_dir_e
            right = -dn * ce + de * cn
            extra = cfg.current_shear_1ps * right
            vn += extra * cn
            ve += extra * ce
            s = cfg.current_shear_1ps
            gnn += -s * ce * cn
            gne += s * cn * cn
            gen += -s * ce * ce
            gee += s * cn * ce
        for eddy in cfg.eddies:
            dn = north_m - eddy.north_m
            de = east_m - eddy.east_m
            s2 = eddy.radius_m * eddy.radius_m
            f = math.exp(-(dn * dn + de * de) / (2.0 * s2))
            c = eddy.peak_speed_mps * math.sqrt(math.e) / eddy.radius_m
            vn += -c * f * de
            ve += c * f * dn
            gnn += c * f * de * dn / s2
            gne += -c * f * (1.0 - de * de / s2)
            gen += c * f * (1.0 - dn * dn / s2)
            gee += -c * f * dn * de / s2
        return vn, ve, gnn, gne, gen, gee

    # --- wind ----------------------------------------------------------------------
    def wind_ned(self, t_s: float, gust_ned_mps: tuple[float, float] | None = None) -> tuple[float, float]:
        """Wind velocity (the air's motion, north_mps, east_mps) at time t_s, with a
        hull's own gust (gust_ned_mps, from gust_ned) added."""
        speed, towards = self._wind_speed_towards(t_s, gust_ned_mps)
        return speed * math.cos(towards), speed * math.sin(towards)

    def wind_speed_from(self, t_s: float) -> tuple[float, float]:
        """(speed_mps, from_rad) of the wind at t_s, gusts included."""
        speed, towards = self._wind_speed_towards(t_s)
        return speed, wrap_pi(towards - math.pi)

    def gust_ned(self, gusts: Sequence[tuple[float, float | None]]) -> tuple[float, float] | None:
        """The air velocity (north_mps, east_mps) of gusts (speed_mps, from_deg) laid
        on one hull beyond the scenario's wind, from_deg None meaning the mean wind's
        direction; None when there are none."""
        if not gusts:
            return None
        north = east = 0.0
        for speed_mps, from_deg in gusts:
            towards = self._wind_towards_rad if from_deg is None else math.radians(from_deg) + math.pi
            north += speed_mps * math.cos(towards)
            east += speed_mps * math.sin(towards)
        return north, east

    def _wind_speed_towards(self, t_s: float, gust_ned_mps: tuple[float, float] | None = None
                            ) -> tuple[float, float]:
        cfg = self.config
        speed = cfg.wind_speed_mps
        towards = self._wind_towards_rad
        if cfg.gust_std_mps > 0.0:
            speed = max(0.0, speed + self._gust.value(t_s))
        if cfg.gust_direction_std_deg > 0.0:
            towards += self._gust_dir.value(t_s)
        if gust_ned_mps is not None:
            north = speed * math.cos(towards) + gust_ned_mps[0]
            east = speed * math.sin(towards) + gust_ned_mps[1]
            return math.hypot(north, east), math.atan2(east, north)
        return speed, towards

    def wind_force(self, hull: HullModel, t_s: float, heading_rad: float,
                   surge_mps: float, sway_mps: float) -> tuple[float, float, float]:
        """Wind load (X N, Y N, N N*m) in body axes from the relative wind, with
        Fossen (2021) sec. 10.1 coefficients C_X = -cx cos(g), C_Y = cy sin(g),
        C_N = cn sin(2g), g = -atan2(v_rw, u_rw) the angle of attack."""
        speed, towards = self._wind_speed_towards(t_s)
        return wind_load(hull, speed, towards, heading_rad, surge_mps, sway_mps,
                         self.config.air_density_kgpm3)

    # --- waves ---------------------------------------------------------------------
    def _build_waves(self) -> None:
        cfg = self.config
        rng = self._wave_rng
        n = cfg.wave_components
        self.wave_omega_radps = np.zeros(0)
        self.wave_amplitude_m = np.zeros(0)
        self.wave_phase_rad = np.zeros(0)
        # waves travel towards from + 180 deg
        beta = math.radians(cfg.wave_from_deg) + math.pi
        self._wave_beta = beta
        self.wave_number_radpm = np.zeros(0)
        self._amp_list: list[float] = []
        self._w_list: list[float] = []
        self._kn: list[float] = []
        self._ke: list[float] = []
        self._ph: list[float] = []
        self._acc_amp: list[float] = []
        if cfg.wave_hs_m <= 0.0:
            return
        wp = 2.0 * math.pi / cfg.wave_tp_s
        w_lo, w_hi = cfg.wave_min_freq_factor * wp, cfg.wave_max_freq_factor * wp
        dw = (w_hi - w_lo) / n
        # one random frequency inside each equal-width bin: the sum does not repeat
        # with period 2 pi / dw as equally spaced components would
        omega = w_lo + dw * (np.arange(n) + rng.uniform(0.05, 0.95, n))
        amp = np.sqrt(2.0 * jonswap_spectrum(omega, cfg.wave_hs_m, cfg.wave_tp_s, cfg.wave_gamma) * dw)
        # rescale so this realisation has exactly the requested Hs = 4 sqrt(m0)
        m0 = 0.5 * float(np.sum(amp ** 2))
        amp *= cfg.wave_hs_m / (4.0 * math.sqrt(m0))
        phase = rng.uniform(0.0, 2.0 * math.pi, n)
        self.wave_omega_radps = omega
        self.wave_amplitude_m = amp
        self.wave_phase_rad = phase
        k = omega ** 2 / GRAVITY_MPS2            # deep-water dispersion
        self.wave_number_radpm = k
        self._amp_list = amp.tolist()
        self._w_list = omega.tolist()
        # phase at a point: omega t - k (N cos beta + E sin beta) + phase
        self._kn = (k * math.cos(beta)).tolist()
        self._ke = (k * math.sin(beta)).tolist()
        self._ph = phase.tolist()
        self._acc_amp = (omega ** 2 * amp).tolist()  # surface particle acceleration

    def wave_elevation_m(self, t_s: float, north_m: float, east_m: float) -> float:
        """Sea-surface elevation (m, up positive) at a point and time."""
        return sum(a * math.cos(w * t_s - kn * north_m - ke * east_m + p)
                   for a, w, kn, ke, p in zip(self._amp_list, self._w_list, self._kn,
                                              self._ke, self._ph))

    def bind(self, hull: HullModel) -> "BoundEnvironment":
        """Per-hull precomputation of the wave loads (done once per boat)."""
        return BoundEnvironment(self, hull)

    def wave_force(self, hull: HullModel, t_s: float, north_m: float, east_m: float,
                   heading_rad: float) -> tuple[float, float, float]:
        """First-order wave load (X N, Y N, N N*m) in body axes (see BoundEnvironment)."""
        return self.bind(hull).wave_force(t_s, north_m, east_m, heading_rad)

    def forces(self, hull: HullModel, t_s: float, north_m: float, east_m: float,
               heading_rad: float, surge_mps: float, sway_mps: float) -> tuple[float, float, float]:
        """Wind plus wave load on a boat in body axes."""
        return self.bind(hull).forces(t_s, north_m, east_m, heading_rad, surge_mps, sway_mps)


class BoundEnvironment:
    """The environment as seen by one hull: wave-load constants precomputed.

    Wave load per component i (long-wave approximation, docs/physics.md):
    the water's horizontal acceleration at mid-draft, a_i = omega_i^2 A_i
    exp(-k_i T/2) sin(theta_i), acts on the displaced mass plus added mass
    (Froude-Krylov plus diffraction, Morison/G.I. Taylor inertia force), averaged
    over the hull length with the phase k_i x cos(chi) along the hull:
        X_i = -(m - X_udot) a_i cos(chi) sinc(z_i)
        Y_i = -(m - Y_vdot) a_i sin(chi) sinc(z_i)
        N_i = -(m - Y_vdot)/L a_i' sin(chi) h(z_i) cos(theta_i)
    with chi the wave travel direction relative to the bow, z_i = k_i L cos(chi)/2,
    h(z) = (L^2/2)(cos z / z - sin z / z^2). Zero mean by construction; no drift.
    """

    __slots__ = ("env", "hull", "_wx", "_wy", "_wn", "_amp", "_w", "_kn", "_ke", "_ph", "_kl2",
                 "_n", "_beta", "_has_waves", "_has_wind", "_wind_k")

    def __init__(self, env: Environment, hull: HullModel) -> None:
        self.env = env
        self.hull = hull
        self._has_waves = env.config.wave_hs_m > 0.0
        self._has_wind = env.config.wind_speed_mps > 0.0 or env.config.gust_std_mps > 0.0
        self._beta = env._wave_beta
        if self._has_waves:
            k = env.wave_number_radpm
            att = np.exp(-k * hull.draft_m * 0.5)
            amp = np.asarray(env._acc_amp) * att
            self._amp = amp.tolist()
            self._w = env._w_list
            self._kn = env._kn
            self._ke = env._ke
            self._ph = env._ph
            self._kl2 = (k * hull.length_m * 0.5).tolist()
            self._n = len(self._amp)
        self._wx = hull.mass_kg - hull.X_udot
        self._wy = hull.mass_kg - hull.Y_vdot
        self._wn = self._wy / hull.length_m

    def current(self, north_m: float, east_m: float):
        """(v_n, v_e, grad_or_None) of the current at a point."""
        env = self.env
        if env.current_is_uniform:
            return env._cur_n, env._cur_e, None
        vn, ve, a, b, c, d = env.current_ned_and_gradient(north_m, east_m)
        return vn, ve, (a, b, c, d)

    def wave_force(self, t_s: float, north_m: float, east_m: float,
                   heading_rad: float) -> tuple[float, float, float]:
        if not self._has_waves:
            return 0.0, 0.0, 0.0
        chi = self._beta - heading_rad
        cchi = math.cos(chi)
        schi = math.sin(chi)
        half_l = 0.5 * self.hull.length_m
        sum_s = 0.0   # sum of amplitude * sinc * sin(theta)
        sum_h = 0.0   # sum of amplitude * h(z) * cos(theta)
        sin = math.sin
        cos = math.cos
        for amp, w, kn, ke, ph, kl2 in zip(self._amp, self._w, self._kn, self._ke, self._ph, self._kl2):
            theta = w * t_s - kn * north_m - ke * east_m + ph
            z = kl2 * cchi
            if -1e-3 < z < 1e-3:
                sinc = 1.0 - z * z / 6.0
                h = -z / 3.0 * half_l * half_l * 2.0       # (L^2/2) * (-z/3)
            else:
                sz = sin(z)
                cz = cos(z)
                sinc = sz / z
                h = 2.0 * half_l * half_l * (cz / z - sz / (z * z))
            sum_s += amp * sinc * sin(theta)
            sum_h += amp * h * cos(theta)
        return (-self._wx * cchi * sum_s,
                -self._wy * schi * sum_s,
                -self._wn * schi * sum_h)

    def wind_force(self, t_s: float, heading_rad: float, surge_mps: float, sway_mps: float,
                   gust_ned_mps: tuple[float, float] | None = None) -> tuple[float, float, float]:
        if not self._has_wind and gust_ned_mps is None:
            return 0.0, 0.0, 0.0
        speed, towards = self.env._wind_speed_towards(t_s, gust_ned_mps)
        return wind_load(self.hull, speed, towards, heading_rad, surge_mps, sway_mps,
                         self.env.config.air_density_kgpm3)

    def forces(self, t_s: float, north_m: float, east_m: float, heading_rad: float,
               surge_mps: float, sway_mps: float, gust_ned_mps: tuple[float, float] | None = None
               ) -> tuple[float, float, float]:
        """Wind (with the hull's own gust, if any) plus wave load in body axes."""
        wx, wy, wn = self.wind_force(t_s, heading_rad, surge_mps, sway_mps, gust_ned_mps)
        if not self._has_waves:
            return wx, wy, wn
        ax, ay, an = self.wave_force(t_s, north_m, east_m, heading_rad)
        return wx + ax, wy + ay, wn + an


def wind_load(hull: HullModel, wind_speed_mps: float, wind_towards_rad: float, heading_rad: float,
              surge_mps: float, sway_mps: float, air_density_kgpm3: float = 1.225
              ) -> tuple[float, float, float]:
    """Wind force (X, Y, N) in body axes (Fossen 2021 sec. 10.1).

    surge/sway are the boat's velocity over ground; the relative wind is the
    boat's velocity minus the air's, both in body axes.
    """
    rel = heading_rad - wind_towards_rad
    u_w = wind_speed_mps * math.cos(rel)      # air velocity in body axes
    v_w = -wind_speed_mps * math.sin(rel)
    u_rw = surge_mps - u_w
    v_rw = sway_mps - v_w
    q = 0.5 * air_density_kgpm3 * (u_rw * u_rw + v_rw * v_rw)
    if q == 0.0:
        return 0.0, 0.0, 0.0
    gamma = -math.atan2(v_rw, u_rw)
    return (-q * hull.wind_cx * math.cos(gamma) * hull.frontal_area_m2,
            q * hull.wind_cy * math.sin(gamma) * hull.lateral_area_m2,
            q * hull.wind_cn * math.sin(2.0 * gamma) * hull.lateral_area_m2 * hull.length_m)


class _GaussMarkov:
    """First-order Gauss-Markov process x_{k+1} = a x_k + std sqrt(1 - a^2) w_k,
    a = exp(-h/T), on a fixed time grid h, started stationary; linear
    interpolation between grid points. Deterministic in the seed: normals are
    drawn in fixed blocks, and every grid value is kept, so queries may come in
    any order (boats are stepped one after another through the same interval)
    and each costs the same."""

    _BLOCK = 4096

    def __init__(self, std: float, time_constant_s: float, step_s: float,
                 seed: np.random.SeedSequence) -> None:
        self.std = std
        self.step_s = step_s
        self.a = math.exp(-step_s / time_constant_s)
        self.b = std * math.sqrt(1.0 - self.a * self.a)
        self._rng = np.random.Generator(np.random.PCG64(seed))
        self._normals: list[float] = []
        self._pos = 0
        self._x = [self.std * self._normal()]      # x at grid points 0, 1, 2, ...

    def _normal(self) -> float:
        if self._pos >= len(self._normals):
            self._normals = self._rng.standard_normal(self._BLOCK).tolist()
            self._pos = 0
        v = self._normals[self._pos]
        self._pos += 1
        return v

    def value(self, t_s: float) -> float:
        if self.std == 0.0:
            return 0.0
        if t_s < 0.0:
            t_s = 0.0
        pos = t_s / self.step_s
        k = int(pos)
        x = self._x
        while len(x) <= k + 1:
            x.append(self.a * x[-1] + self.b * self._normal())
        frac = pos - k
        return x[k] + frac * (x[k + 1] - x[k])
