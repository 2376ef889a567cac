"""`sensor` fidelity: geometry, field of view, range, occlusion, noise, dropouts."""
import math

import numpy as np
import pytest

from hil_sim.sensing.relative_sensor import (CameraFov, RelativeSensor, RelativeSensorConfig,
                                             SensingConfigError, detection_probability,
                                             observations_header_json,
                                             range_bearing_covariance,
                                             relative_sensor_config_from_mapping)
from onboard.perception.record import NeighbourRecord, record_from_wire, records_from_packet

EXACT = dict(range_sigma_floor_m=0.0, range_sigma_per_m2=0.0, bearing_sigma_rad=0.0,
             bearing_sigma_per_m_rad=0.0, dropout_probability=0.0)


def observe(config, north, east, heading, seed=0):
    sensor = RelativeSensor(config, seed)
    return sensor.observe(1.0, list(range(1, len(north) + 1)), np.array(north, float),
                          np.array(east, float), np.array(heading, float))


def test_records_are_in_the_observers_body_frame():
    # boat 1 heads east; boat 2 is 10 m north of it: that is 10 m to port (y < 0)
    records = observe(RelativeSensorConfig(**EXACT), [0, 10], [0, 0], [math.pi / 2, 0])
    (seen,) = records[1]
    assert seen.neighbour_id == 2
    assert seen.x_fwd_m == pytest.approx(0, abs=1e-9)
    assert seen.y_stbd_m == pytest.approx(-10)
    (back,) = records[2]          # boat 2 heads north; boat 1 is 10 m astern
    assert back.x_fwd_m == pytest.approx(-10)


def test_range_limit_and_field_of_view():
    forward_only = RelativeSensorConfig(cameras=(CameraFov(0.0, 90.0),), range_max_m=20.0, **EXACT)
    records = observe(forward_only, [0, 15, -5, 30], [0, 0, 0, 0], [0, 0, 0, 0])
    assert [r.neighbour_id for r in records[1]] == [2]      # 3 is astern, 4 beyond range


def test_nearer_boat_occludes_the_one_behind_it():
    records = observe(RelativeSensorConfig(**EXACT), [0, 5, 10], [0, 0, 0.2], [0, 0, 0])
    assert [r.neighbour_id for r in records[1]] == [2]
    assert sorted(r.neighbour_id for r in records[2]) == [1, 3]


def test_noise_grows_with_range_and_is_seeded():
    config = RelativeSensorConfig(dropout_probability=0.0)
    near = [observe(config, [0, 5], [0, 0], [0, 0], seed=s)[1][0] for s in range(300)]
    far = [observe(config, [0, 20], [0, 0], [0, 0], seed=s)[1][0] for s in range(300)]
    assert np.std([r.x_fwd_m for r in far]) > 5 * np.std([r.x_fwd_m for r in near])
    assert np.std([r.x_fwd_m for r in far]) == pytest.approx(0.005 + 3e-4 * 400, rel=0.2)
    # bearing: 0.02 deg + 0.02 deg per metre, so 0.42 deg across the line of sight at 20 m
    assert np.std([r.y_stbd_m for r in far]) == pytest.approx(20 * math.radians(0.42), rel=0.2)
    assert observe(config, [0, 20], [0, 0], [0, 0], seed=3)[1][0] == \
        observe(config, [0, 20], [0, 0], [0, 0], seed=3)[1][0]


def test_detection_falls_off_beyond_the_full_detection_range():
    """Calibrated on the camera path: all detected to 21 m, ~75 % at 25 m, none at 30."""
    config = RelativeSensorConfig(**{**EXACT, "range_max_m": 30.0, "range_full_detection_m": 21.0})
    sensor = RelativeSensor(config, 2)

    def rate(distance):
        return sum(len(sensor.observe(0, [1, 2], np.array([0.0, distance]), np.zeros(2), np.zeros(2))[1])
                   for _ in range(1000)) / 1000

    assert rate(20.0) == 1.0
    assert rate(25.0) == pytest.approx(1 - (4 / 9) ** 2, abs=0.05)
    assert rate(30.5) == 0.0
    assert detection_probability(np.array([0.0, 21.0, 30.0, 31.0]), config).tolist() == [1.0, 1.0, 0.0, 0.0]


def test_dropouts_happen_at_the_configured_rate():
    config = RelativeSensorConfig(**{**EXACT, "dropout_probability": 0.3})
    sensor = RelativeSensor(config, 1)
    seen = sum(len(sensor.observe(0, [1, 2], np.array([0.0, 5]), np.zeros(2), np.zeros(2))[1])
               for _ in range(2000))
    assert seen / 2000 == pytest.approx(0.7, abs=0.04)


def test_covariance_is_radial_along_the_line_of_sight():
    xx, xy, yy = range_bearing_covariance(10.0, 0.0, 0.5, 0.01)
    assert (xx, xy, yy) == pytest.approx((0.25, 0.0, 0.01))
    xx, xy, yy = range_bearing_covariance(10.0, math.pi / 4, 0.5, 0.0)
    assert xx == pytest.approx(0.125) and yy == pytest.approx(0.125) and xy == pytest.approx(0.125)


def test_the_written_json_header_parses_to_exactly_the_rounded_records():
    """The fast writer writes the boat's own wire form (NeighbourRecord.to_wire),
    and the boat reads back the records the sensor made, rounded."""
    import json
    rng = np.random.default_rng(4)
    n = 9
    records = observe(RelativeSensorConfig(), rng.uniform(0, 25, n), rng.uniform(0, 25, n),
                      rng.uniform(-3.2, 3.2, n), seed=4)
    for boat_id, mine in records.items():
        assert all(isinstance(r, NeighbourRecord) and r.capture_ms == 1000 for r in mine)
        parsed = json.loads(observations_header_json(1234, mine))
        assert parsed == {"type": "observations", "time_boot_ms": 1234,
                          "records": [r.to_wire() for r in mine]}
        back, problems = records_from_packet(parsed, offset_ms=-234)
        assert problems == []
        assert back == [record_from_wire(r.to_wire(), 1000) for r in mine]
    assert sum(len(r) for r in records.values()) > 20      # enough records to mean something
    assert json.loads(observations_header_json(5, [])) == {"type": "observations", "time_boot_ms": 5,
                                                           "records": []}


def test_single_boat_sees_nothing():
    assert observe(RelativeSensorConfig(), [0], [0], [0]) == {1: []}


def test_config_errors_name_the_key():
    with pytest.raises(SensingConfigError, match="sensing.range_maxx_m: unknown key"):
        relative_sensor_config_from_mapping({"range_maxx_m": 3})
    with pytest.raises(SensingConfigError, match="sensing.latency_s: expected a number"):
        relative_sensor_config_from_mapping({"latency_s": "soon"})
    assert relative_sensor_config_from_mapping({"fidelity": "sensor", "range_max_m": 12}).range_max_m == 12
