"""`sensor` fidelity: what each boat's camera rig would report about its
neighbours, made directly from the simulator's truth with a noise, field of
view, range, occlusion, dropout and latency model, instead of rendering
pixels. The model's numbers are meant to be calibrated against the `camera`
fidelity (rendered frames through the real detector); docs/sensing.md says
how they were chosen.

Frames: truth is world NED; records are in the observer's body frame (x
forward, y starboard), the only frame the formation controller ever sees.
They are the boat's own NeighbourRecord (onboard/perception/record.py), and
their JSON is its wire form.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from hil_sim.obstacles import Obstacle, silhouette_ends
from onboard.angles import wrap_pi_array
from onboard.perception.hazard import HazardRecord
from onboard.perception.record import NeighbourRecord
from onboard.perception.tag_layout import BOAT_TAG_STRIDE


@dataclass(frozen=True)
class CameraFov:
    yaw_deg: float           # optical axis relative to the bow, clockwise positive
    hfov_deg: float


@dataclass(frozen=True)
class RelativeSensorConfig:
    # a ring of four cameras, each 90 deg wide, sees all around
    cameras: tuple[CameraFov, ...] = (CameraFov(0.0, 90.0), CameraFov(90.0, 90.0),
                                      CameraFov(180.0, 90.0), CameraFov(-90.0, 90.0))
    # Numbers calibrated against the camera fidelity on the swarm's rig (90 deg
    # cameras, 0.4 m boat tags, daylight; tools/sensing_calibration.py,
    # docs/docking.md "Camera against sensor fidelity"): detection was 100 % to 21 m,
    # ~75 % at 25 m, ~0 at 30 m; here every neighbour within range_full_detection_m
    # is detected, and beyond it the chance falls as 1 - ((d - full)/(max - full))^2
    # (0.80 at 25 m) to 0 at range_max_m.
    range_max_m: float = 30.0
    range_full_detection_m: float = 21.0
    range_min_m: float = 0.3
    # range sigma = range_sigma_floor_m + range_sigma_per_m2 * d^2 (AprilTag range
    # error grows with the square of the distance: a tag's pixel size falls as
    # 1/d and the range error of a planar target goes as d^2 / (f * size)); the
    # camera path measured ~0.005 + 3e-4 d^2 out to 25 m (2-4 times less within 15 m)
    range_sigma_floor_m: float = 0.005
    range_sigma_per_m2: float = 3e-4
    # bearing sigma = bearing_sigma_rad + bearing_sigma_per_m_rad * d: measured
    # 0.01-0.1 deg near, 0.2-0.6 deg at 12-25 m (the tag's corners get fewer pixels)
    bearing_sigma_rad: float = math.radians(0.02)
    bearing_sigma_per_m_rad: float = math.radians(0.02)
    # The renderer saw no dropouts in daylight; 5 % stands for what it does not
    # render (glare, spray, motion blur from roll), on purpose pessimistic.
    dropout_probability: float = 0.05
    latency_s: float = 0.1
    hull_radius_m: float = 0.6          # occluding disc of a neighbouring hull
    rate_hz: float = 10.0
    # Obstacles (sandbars, point hazards) are reported by the nearest point of
    # their edge and the two points where they end as seen from the boat (both
    # within this range), with the same range and bearing noise; a sandbar is
    # low and wide, so neither occlusion nor dropout hides it. The range is the
    # tags' (range_max_m): a bar is far larger than a tag, and a boat must see
    # where a bar of a few tens of metres ends to choose the same end as the others.
    hazard_range_m: float = 30.0


# One record as JSON, written directly: %.4f and %.3e parse back to exactly the
# floats NeighbourRecord.to_wire() rounds to, at a fraction of json.dumps's cost
# per record. The sensor's records always carry a tag and a covariance.
_RECORD_JSON = ('{"neighbour_id":%d,"tag_id":%d,"x_fwd_m":%.4f,"y_stbd_m":%.4f,'
                '"cov_m2":[%.3e,%.3e,%.3e]}')


def observations_header_json(time_boot_ms: int, records: list[NeighbourRecord],
                             hazards: list[HazardRecord] | None = None) -> bytes:
    """The header of an `observations` packet (onboard/perception/wire.py) as JSON
    text: {"type": "observations", "time_boot_ms": ..., "records": [to_wire()...]}
    for records with a tag_id and a covariance, as the sensor makes them; with
    hazards, also "hazards": [to_wire()...] (none: no such key)."""
    body = ",".join([_RECORD_JSON % (r.neighbour_id, r.tag_id, r.x_fwd_m, r.y_stbd_m, *r.cov_m2)
                     for r in records])
    extra = ""
    if hazards:
        extra = ',"hazards":' + json.dumps([h.to_wire() for h in hazards], separators=(",", ":"))
    return f'{{"type":"observations","time_boot_ms":{int(time_boot_ms)},"records":[{body}]{extra}}}'.encode()


def boat_tag_id(boat_id: int) -> int:
    """The tag id the records name a neighbour by (its bow tag; see docs/sensing.md)."""
    return BOAT_TAG_STRIDE * boat_id


def _range_bearing(d_north_m: float, d_east_m: float, cos_h: float, sin_h: float) -> tuple[float, float]:
    """Distance and body-frame bearing of a world NED offset, for a boat whose heading
    has cosine cos_h and sine sin_h."""
    x_body = cos_h * d_north_m + sin_h * d_east_m          # world NED -> body
    y_body = -sin_h * d_north_m + cos_h * d_east_m
    return math.hypot(d_north_m, d_east_m), math.atan2(y_body, x_body)


@dataclass
class RelativeSensor:
    """Observation records for every boat from the truth of all of them."""

    config: RelativeSensorConfig
    seed: int
    _rng: np.random.Generator = field(init=False)
    _hazard_rng: np.random.Generator = field(init=False)

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        # the obstacles' noise is a stream of its own: adding an obstacle does not
        # change what the boats see of each other
        self._hazard_rng = np.random.default_rng([self.seed, 1])

    def observe_obstacles(self, time_s: float, boat_ids: list[int], north_m: np.ndarray, east_m: np.ndarray,
                          heading_rad: np.ndarray, obstacles: tuple[Obstacle, ...]
                          ) -> dict[int, list[HazardRecord]]:
        """Per boat, the nearest edge point of every obstacle within hazard_range_m
        that one of its cameras covers (or that the boat is on), and where the
        obstacle ends as the boat sees it (hil_sim/obstacles.py silhouette_ends),
        body frame, each point noisy in range and bearing as a neighbour's position."""
        cfg = self.config
        capture_ms = round(time_s * 1000.0)
        out: dict[int, list[HazardRecord]] = {b: [] for b in boat_ids}
        for i, boat_id in enumerate(boat_ids):
            cos_h, sin_h = math.cos(heading_rad[i]), math.sin(heading_rad[i])
            for obstacle in obstacles:
                near = obstacle.nearest(float(north_m[i]), float(east_m[i]))
                if near.distance_m > cfg.hazard_range_m:
                    continue
                _, bearing = _range_bearing(near.north_m - north_m[i], near.east_m - east_m[i], cos_h, sin_h)
                if not near.inside and not any(
                        abs(math.remainder(bearing - math.radians(c.yaw_deg), 2 * math.pi))
                        <= math.radians(c.hfov_deg) / 2 for c in cfg.cameras):
                    continue
                x, y = self._noisy_point(near.distance_m, bearing)
                ends = silhouette_ends(obstacle, float(north_m[i]), float(east_m[i]), cfg.hazard_range_m)
                if ends is not None:
                    ends = tuple(self._noisy_point(*_range_bearing(n - north_m[i], e - east_m[i], cos_h, sin_h))
                                 for n, e in ends)
                out[boat_id].append(HazardRecord(obstacle.obstacle_id, capture_ms, x, y, near.inside, ends))
        return out

    def _noisy_point(self, distance_m: float, bearing_rad: float) -> tuple[float, float]:
        """A point seen at distance_m and bearing_rad, body frame, with the range and
        bearing noise of a neighbour at that distance."""
        cfg, d = self.config, distance_m
        r = d + (cfg.range_sigma_floor_m + cfg.range_sigma_per_m2 * d * d) * self._hazard_rng.standard_normal()
        b = bearing_rad + (cfg.bearing_sigma_rad + cfg.bearing_sigma_per_m_rad * d) * self._hazard_rng.standard_normal()
        r = max(r, 0.0)
        return r * math.cos(b), r * math.sin(b)

    def observe(self, time_s: float, boat_ids: list[int], north_m: np.ndarray, east_m: np.ndarray,
                heading_rad: np.ndarray) -> dict[int, list[NeighbourRecord]]:
        cfg = self.config
        n = len(boat_ids)
        records: dict[int, list[NeighbourRecord]] = {b: [] for b in boat_ids}
        if n < 2:
            return records
        d_north = north_m[None, :] - north_m[:, None]        # [i, j]: j relative to i, world NED
        d_east = east_m[None, :] - east_m[:, None]
        distance = np.hypot(d_north, d_east)
        cos_h, sin_h = np.cos(heading_rad)[:, None], np.sin(heading_rad)[:, None]
        # world NED -> body of observer i (rotation by -heading_i)
        x_body = cos_h * d_north + sin_h * d_east
        y_body = -sin_h * d_north + cos_h * d_east
        bearing = np.arctan2(y_body, x_body)
        visible = (distance >= cfg.range_min_m) & (distance <= cfg.range_max_m)
        np.fill_diagonal(visible, False)
        in_view = np.zeros_like(visible)
        for camera in cfg.cameras:
            off_axis = wrap_pi_array(bearing - math.radians(camera.yaw_deg))
            in_view |= np.abs(off_axis) <= math.radians(camera.hfov_deg) / 2
        visible &= in_view
        visible &= ~self._occluded(distance, bearing)
        visible &= self._rng.random((n, n)) >= cfg.dropout_probability
        visible &= self._rng.random((n, n)) < detection_probability(distance, cfg)
        range_sigma = cfg.range_sigma_floor_m + cfg.range_sigma_per_m2 * distance ** 2
        range_noisy = distance + range_sigma * self._rng.standard_normal((n, n))
        bearing_sigma = cfg.bearing_sigma_rad + cfg.bearing_sigma_per_m_rad * distance
        bearing_noisy = bearing + bearing_sigma * self._rng.standard_normal((n, n))
        # every record's numbers at once; only the records themselves are made one by one
        obs_i, obs_j = np.nonzero(visible)
        r, b = range_noisy[obs_i, obs_j], bearing_noisy[obs_i, obs_j]
        x_fwd, y_stbd = (r * np.cos(b)).tolist(), (r * np.sin(b)).tolist()
        xx, xy, yy = (c.tolist() for c in range_bearing_covariance(
            distance[obs_i, obs_j], bearing[obs_i, obs_j], range_sigma[obs_i, obs_j],
            bearing_sigma[obs_i, obs_j]))
        capture_ms = round(time_s * 1000.0)
        for k, (i, j) in enumerate(zip(obs_i.tolist(), obs_j.tolist())):
            records[boat_ids[i]].append(NeighbourRecord(
                neighbour_id=boat_ids[j], capture_ms=capture_ms, x_fwd_m=x_fwd[k], y_stbd_m=y_stbd[k],
                cov_m2=(xx[k], xy[k], yy[k]), tag_id=boat_tag_id(boat_ids[j])))
        return records

    def _occluded(self, distance: np.ndarray, bearing: np.ndarray) -> np.ndarray:
        """j is hidden from i when a nearer boat k covers the bearing to j."""
        radius = self.config.hull_radius_m
        with np.errstate(divide="ignore", invalid="ignore"):
            half_width = np.arcsin(np.clip(radius / np.maximum(distance, 1e-9), 0.0, 1.0))  # [i, k]
        separation = np.abs(wrap_pi_array(bearing[:, :, None] - bearing[:, None, :]))  # [i, j, k]
        nearer = distance[:, None, :] < distance[:, :, None]                                   # d_ik < d_ij
        blocks = nearer & (separation < half_width[:, None, :])
        n = distance.shape[0]
        idx = np.arange(n)
        blocks[idx, :, idx] = False          # an observer does not hide things from itself
        blocks[:, idx, idx] = False          # nor does a boat hide itself
        return blocks.any(axis=2)


def detection_probability(distance_m: np.ndarray, cfg: RelativeSensorConfig) -> np.ndarray:
    """Chance that a tag in view and not occluded is detected, by distance: 1 out to
    range_full_detection_m, then 1 - ((d - full) / (max - full))^2, 0 beyond range_max_m."""
    full, far = cfg.range_full_detection_m, cfg.range_max_m
    if far <= full:
        return (distance_m <= far).astype(float)
    fraction = np.clip((distance_m - full) / (far - full), 0.0, 1.0)
    return np.where(distance_m <= far, 1.0 - fraction ** 2, 0.0)


def range_bearing_covariance(range_m, bearing_rad, range_sigma_m, bearing_sigma_rad):
    """Body-frame (x, y) covariance (xx, xy, yy) of a point measured as range and
    bearing; floats or numpy arrays of them."""
    c, s = np.cos(bearing_rad), np.sin(bearing_rad)
    radial = range_sigma_m ** 2
    tangential = (range_m * bearing_sigma_rad) ** 2
    xx = radial * c * c + tangential * s * s
    yy = radial * s * s + tangential * c * c
    xy = (radial - tangential) * c * s
    return xx, xy, yy


class SensingConfigError(ValueError):
    """A scenario's `sensing:` section names an unknown key or a bad value."""


def relative_sensor_config_from_mapping(data: dict | None, where: str = "sensing") -> RelativeSensorConfig:
    """Scenario `sensing:` keys (other than `fidelity`) override the defaults."""
    defaults = RelativeSensorConfig()
    if not data:
        return defaults
    values = {}
    for key, raw in data.items():
        if key == "fidelity":
            continue
        if key == "cameras":
            try:
                values[key] = tuple(CameraFov(float(c["yaw_deg"]), float(c["hfov_deg"])) for c in raw)
            except (TypeError, KeyError, ValueError):
                raise SensingConfigError(f"{where}.cameras: expected a list of {{yaw_deg, hfov_deg}}, "
                                         f"got {raw!r}") from None
            continue
        if key not in RelativeSensorConfig.__dataclass_fields__:
            known = ", ".join(sorted(RelativeSensorConfig.__dataclass_fields__) + ["fidelity"])
            raise SensingConfigError(f"{where}.{key}: unknown key; known keys: {known}")
        if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not math.isfinite(raw) or raw < 0:
            raise SensingConfigError(f"{where}.{key}: expected a number >= 0, got {raw!r}")
        values[key] = float(raw)
    if values.get("dropout_probability", 0.0) > 1.0:
        raise SensingConfigError(f"{where}.dropout_probability: expected 0..1")
    return RelativeSensorConfig(**{**defaults.__dict__, **values})
