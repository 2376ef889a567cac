"""Configuration of the own-state estimator (EKF) and of the paper's EWMA baseline.

Frozen dataclasses with defaults; every value is checked when the object is
made, and a bad one raises ``ValueError`` naming the class, the field and what
was expected (the boat YAML reader adds the file and key path). SI units and
radians; the unit is in the field name.

Noise densities: the motion model is driven by continuous white noise. A field
``*_noise_<unit>_per_rthz`` is the square root of that noise's power spectral
density, i.e. the 1-sigma change of the driven quantity's *rate* over one
second is that many units. For example ``surge_accel_noise_mps2_per_rthz = 0.1``
lets the surge speed random-walk by 0.1 m/s in 1 s and 0.32 m/s in 10 s.

The default numbers are for a ~1 m electric boat at up to ~2 m/s with a
consumer GNSS receiver and a compass-aided AHRS; where they come from is said
next to each. The camera (cube) numbers are placeholders until
``scarab bench tags`` measures the camera path (see docs/estimation.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from scipy.stats import chi2

# Measurement kinds the EKF knows; gates, counters and logs use these names.
MEASUREMENT_KINDS = ("heading", "yaw_rate", "gps_position", "gps_velocity",
                     "cube_pose", "cube_relative")
# Kinds that fix the boat's position; accepting one of them clears the
# consecutive-rejection count of all of them (see GateConfig).
POSITION_KINDS = ("gps_position", "cube_pose", "cube_relative")


def _check(obj, name: str, ok: bool, expected: str) -> None:
    if not ok:
        raise ValueError(f"{type(obj).__name__}.{name} must be {expected} "
                         f"(got {getattr(obj, name)!r})")


def _positive(obj, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        _check(obj, name, isinstance(value, (int, float)) and not isinstance(value, bool)
               and math.isfinite(value) and value > 0.0, "a finite number > 0")


def _non_negative(obj, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        _check(obj, name, isinstance(value, (int, float)) and not isinstance(value, bool)
               and math.isfinite(value) and value >= 0.0, "a finite number >= 0")


@dataclass(frozen=True, slots=True)
class ProcessNoiseConfig:
    """Continuous white-noise densities of the motion model (see module doc)."""
    # Unmodelled position motion (waves, fender contact); small.
    position_noise_m_per_rthz: float = 0.02
    # Unmodelled heading motion (wave yaw) on top of the integrated yaw rate.
    heading_noise_rad_per_rthz: float = 0.002
    # Surge/sway accelerations the constant-velocity model does not know about:
    # a small boat changes speed by ~0.1-0.3 m/s^2 (bench numbers of hil_sim/boats/bay.yaml
    # give ~2 m/s top speed reached in ~5-10 s).
    surge_accel_noise_mps2_per_rthz: float = 0.15
    sway_accel_noise_mps2_per_rthz: float = 0.10
    # Yaw acceleration: rate changes of ~0.2 rad/s within ~1 s when the helm goes over.
    yaw_accel_noise_radps2_per_rthz: float = 0.10
    # Gyro bias instability, a few deg/h -> ~1e-4 rad/s per sqrt(s) is a MEMS figure
    # (e.g. ICM-20602 data sheet: bias stability ~ 4 deg/h); kept generous.
    gyro_bias_noise_radps_per_rthz: float = 1e-4
    # Water current changes slowly (tidal/river: minutes); 0.005 m/s per sqrt(s)
    # = 0.04 m/s over a minute.
    current_noise_mps_per_rthz: float = 0.005

    def __post_init__(self):
        _non_negative(self, *(f.name for f in fields(self)))


@dataclass(frozen=True, slots=True)
class MotionModelConfig:
    """Optional command input of the prediction: when the caller gives a commanded
    surge speed / yaw rate (``MotionInput``), the state relaxes to it with these
    first-order time constants; without one the model is constant-velocity."""
    surge_time_constant_s: float = 3.0
    yaw_rate_time_constant_s: float = 1.0

    def __post_init__(self):
        _positive(self, "surge_time_constant_s", "yaw_rate_time_constant_s")


@dataclass(frozen=True, slots=True)
class ImuNoiseConfig:
    """Attitude measurements (ATTITUDE.yaw / yawspeed, or a raw gyro)."""
    # Compass-aided AHRS heading: ~2 deg white is typical of a calibrated compass on
    # a small electric boat (motor currents); the emulator's EMU_HDG_NOISE plays it.
    heading_sigma_rad: float = math.radians(2.0)
    # Gyro z white noise per sample (MEMS at 10-50 Hz output ~0.2-0.5 deg/s).
    yaw_rate_sigma_radps: float = math.radians(0.5)

    def __post_init__(self):
        _positive(self, "heading_sigma_rad", "yaw_rate_sigma_radps")


@dataclass(frozen=True, slots=True)
class GpsNoiseConfig:
    """GNSS noise. A GNSS position error is mostly slow (atmosphere, multipath,
    orbit errors drift over minutes) plus a little white jitter; consecutive 5 Hz
    fixes are far from independent. Model: error = slow Gauss-Markov bias
    (bias_sigma_m per axis, time constant bias_time_constant_s) + white
    (position_sigma_m per axis, per fix). With EkfConfig.estimate_gps_bias the
    bias is a state; without it the filter treats the sum as white (R =
    position_sigma^2 + bias_sigma^2) and its position covariance is optimistic
    by about the bias (docs/estimation.md)."""
    # u-blox M8-class receivers: 2.5 m CEP horizontal (data sheet), i.e. ~1.5 m
    # 1-sigma per axis in total; split here as 1.3 m slow + 0.7 m white.
    position_sigma_m: float = 0.7
    bias_sigma_m: float = 1.3
    bias_time_constant_s: float = 60.0
    # Doppler velocity: 0.05 m/s (u-blox M8 data sheet, 50%); 0.1 m/s 1-sigma.
    velocity_sigma_mps: float = 0.1

    def __post_init__(self):
        _positive(self, "position_sigma_m", "velocity_sigma_mps", "bias_sigma_m",
                  "bias_time_constant_s")

    @property
    def total_position_sigma_m(self) -> float:
        return math.hypot(self.position_sigma_m, self.bias_sigma_m)


@dataclass(frozen=True, slots=True)
class CubeNoiseConfig:
    """Range-dependent noise of camera fixes against the docking cube.

    sigma(d) = base + linear*d + quadratic*d^2 at range d (m). Range error of a
    tag pose grows ~d^2 (pixel noise over focal length times tag size); lateral
    error of a range-and-bearing fix grows ~d (bearing noise). Defaults: a
    goal of <= 1% median range error at 30 m means sigma(30) ~ 0.3/0.674 = 0.45 m
    -> quadratic ~ 5e-4 1/m. Placeholders until `scarab bench tags` measures them.
    """
    # cube_pose (world pose from inverting camera->cube): isotropic position sigma.
    pose_position_sigma_base_m: float = 0.02
    pose_position_sigma_linear: float = 0.0          # m per m of range
    pose_position_sigma_quadratic_per_m: float = 5e-4
    # cube_pose heading (from the tag's rotation): grows with range.
    pose_heading_sigma_base_rad: float = math.radians(1.0)
    pose_heading_sigma_per_m_rad: float = math.radians(0.3)
    # Heading from a cube pose is used only up to this range: beyond it, the inverted
    # rotation of a far tag is worse than the compass.
    pose_heading_max_range_m: float = 15.0
    use_pose_heading: bool = True
    # cube_relative (level body frame vector to a known point of the cube): along the line of sight
    # the range model above; across it range * bearing sigma.
    relative_range_sigma_base_m: float = 0.02
    relative_range_sigma_quadratic_per_m: float = 5e-4
    relative_bearing_sigma_rad: float = math.radians(0.2)

    def __post_init__(self):
        _positive(self, "pose_position_sigma_base_m", "pose_heading_sigma_base_rad",
                  "pose_heading_max_range_m", "relative_range_sigma_base_m",
                  "relative_bearing_sigma_rad")
        _non_negative(self, "pose_position_sigma_linear", "pose_position_sigma_quadratic_per_m",
                      "pose_heading_sigma_per_m_rad", "relative_range_sigma_quadratic_per_m")
        _check(self, "use_pose_heading", isinstance(self.use_pose_heading, bool), "true or false")


def _default_probability() -> dict[str, float]:
    # The gyro measures a state that changes fast (0.5 rad/s^2 when the helm goes
    # hard over) and gyro outliers are rare: a looser gate (1 in 10^4, 15.1) keeps
    # real manoeuvres from being gated out.
    return {k: (0.9999 if k == "yaw_rate" else 0.999) for k in MEASUREMENT_KINDS}


@dataclass(frozen=True, slots=True)
class GateConfig:
    """Chi-square innovation gates, one probability per measurement kind.

    A measurement with normalised innovation squared y' S^-1 y above
    chi2.ppf(probability, dof) is rejected and counted; dof is the measurement's
    dimension, so a 3-dof cube pose gets a wider threshold than a 1-dof heading.
    0.999 rejects 1 in 1000 good measurements: 10.83 (1 dof), 13.82 (2), 16.27 (3);
    the yaw rate defaults to 0.9999 (15.14).

    After `max_consecutive_rejections` rejections in a row of one kind (and, for
    the position kinds, no position of any kind accepted in between) the filter
    believes the measurement rather than itself: it re-seeds the measured states
    from it (counted as a reset). 0 disables the re-seed.
    """
    probability: dict[str, float] = field(default_factory=lambda: _default_probability())
    max_consecutive_rejections: dict[str, int] = field(default_factory=lambda: {
        "heading": 20, "yaw_rate": 5, "gps_position": 10, "gps_velocity": 0,
        "cube_pose": 10, "cube_relative": 10})

    def __post_init__(self):
        for name, table in (("probability", self.probability),
                            ("max_consecutive_rejections", self.max_consecutive_rejections)):
            _check(self, name, isinstance(table, dict), "a mapping of measurement kind -> value")
            unknown = sorted(set(table) - set(MEASUREMENT_KINDS))
            if unknown:
                raise ValueError(f"GateConfig.{name}: unknown measurement kind(s) {unknown}; "
                                 f"known: {list(MEASUREMENT_KINDS)}")
        # Missing kinds take the default; frozen, so fill through object.__setattr__.
        probability = _default_probability() | dict(self.probability)
        rejections = GateConfig.__dataclass_fields__["max_consecutive_rejections"].default_factory()
        rejections |= dict(self.max_consecutive_rejections)
        for kind, p in probability.items():
            if not (isinstance(p, (int, float)) and 0.0 < p <= 1.0):
                raise ValueError(f"GateConfig.probability[{kind!r}] must be in (0, 1] "
                                 f"(1 = no gate), got {p!r}")
        for kind, n in rejections.items():
            if not (isinstance(n, int) and not isinstance(n, bool) and n >= 0):
                raise ValueError(f"GateConfig.max_consecutive_rejections[{kind!r}] must be an "
                                 f"integer >= 0, got {n!r}")
        object.__setattr__(self, "probability", probability)
        object.__setattr__(self, "max_consecutive_rejections", rejections)

    def threshold(self, kind: str, dof: int) -> float:
        """NIS threshold for `dof` degrees of freedom (inf when the gate is off)."""
        p = self.probability[kind]
        return math.inf if p >= 1.0 else float(chi2.ppf(p, dof))


@dataclass(frozen=True, slots=True)
class InitConfig:
    """1-sigma of the states a first fix does not measure."""
    velocity_sigma_mps: float = 1.0
    yaw_rate_sigma_radps: float = 0.2
    gyro_bias_sigma_radps: float = math.radians(1.0)
    current_sigma_mps: float = 0.3
    # How old the latest heading may be to seed the heading at the first position fix.
    heading_max_age_s: float = 1.0

    def __post_init__(self):
        _positive(self, *(f.name for f in fields(self)))


@dataclass(frozen=True, slots=True)
class EkfConfig:
    """Everything the own-state EKF needs. Defaults are documented field by field
    here and in docs/estimation.md."""
    # Optional states (docs/estimation.md says when they earn their place):
    estimate_gyro_bias: bool = True     # yaw_rate measurement = yaw rate + bias
    estimate_current: bool = True       # surge/sway are through the water, plus a current
    estimate_gps_bias: bool = True      # the slow part of the GNSS error (GpsNoiseConfig)
    # Late measurements are replayed from a state history this long (autopilot time).
    history_s: float = 2.0
    # Prediction sub-steps are at most this long (the model is integrated per step).
    max_step_s: float = 0.05
    # No input at all for longer than this (autopilot time): the state is junk, so
    # the filter starts again from the next fixes (counted in OwnStateEKF.gap_resets).
    max_gap_s: float = 10.0
    process: ProcessNoiseConfig = field(default_factory=ProcessNoiseConfig)
    motion: MotionModelConfig = field(default_factory=MotionModelConfig)
    imu: ImuNoiseConfig = field(default_factory=ImuNoiseConfig)
    gps: GpsNoiseConfig = field(default_factory=GpsNoiseConfig)
    cube: CubeNoiseConfig = field(default_factory=CubeNoiseConfig)
    gates: GateConfig = field(default_factory=GateConfig)
    init: InitConfig = field(default_factory=InitConfig)
    # own_state_from_ekf: a dead-reckoned position counts as fresh while its 1-sigma
    # (largest axis) is below this; beyond it OwnState.position_time_s is the time of
    # the last position fix, so the controllers' staleness check can stop the boat.
    fresh_position_sigma_m: float = 3.0

    def __post_init__(self):
        for name in ("estimate_gyro_bias", "estimate_current", "estimate_gps_bias"):
            _check(self, name, isinstance(getattr(self, name), bool), "true or false")
        _positive(self, "history_s", "max_step_s", "max_gap_s", "fresh_position_sigma_m")
        for name, kind in (("process", ProcessNoiseConfig), ("motion", MotionModelConfig),
                           ("imu", ImuNoiseConfig), ("gps", GpsNoiseConfig),
                           ("cube", CubeNoiseConfig), ("gates", GateConfig),
                           ("init", InitConfig)):
            _check(self, name, isinstance(getattr(self, name), kind), f"a {kind.__name__}")


@dataclass(frozen=True, slots=True)
class EwmaConfig:
    """The paper's fused estimate (section 3.1): a short buffer of GPS and
    reversed-tag positions, averaged with exponential weights.

    The buffer holds the newest `buffer_length` samples of either source not older
    than `max_age_s`; the j-th newest (j = 0, 1, ...) has weight (1 - alpha)^j,
    normalised over the buffer (a classic EWMA, s = alpha*x + (1-alpha)*s, cut to
    the buffer). `cube_weight` scales the cube samples' weights (1 = the paper:
    both sources alike)."""
    buffer_length: int = 10
    alpha: float = 0.3
    max_age_s: float = 1.0
    cube_weight: float = 1.0

    def __post_init__(self):
        _check(self, "buffer_length", isinstance(self.buffer_length, int)
               and not isinstance(self.buffer_length, bool) and self.buffer_length >= 1,
               "an integer >= 1")
        _check(self, "alpha", isinstance(self.alpha, (int, float)) and 0.0 < self.alpha <= 1.0,
               "in (0, 1]")
        _positive(self, "max_age_s", "cube_weight")


@dataclass(frozen=True, slots=True)
class EstimationConfig:
    """`estimation:` - the own-state EKF and the paper's EWMA baseline beside it
    (onboard/localisation.py), for the missions that localise themselves."""
    ekf: EkfConfig = field(default_factory=EkfConfig)
    ewma: EwmaConfig = field(default_factory=EwmaConfig)
    gps_only_baseline: bool = True     # also run the EKF on IMU + GPS alone, for comparison (logged)
