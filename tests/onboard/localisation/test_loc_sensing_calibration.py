"""Two cells of the camera-vs-sensor calibration (sensing_calibration.py): the
camera path's neighbour records at 6 m are centimetre-good and within the
sensor fidelity's range sigma; at 30 m straight ahead the 90-degree camera no
longer sees a 0.4 m tag reliably, which the sensor model's 40 m range does not
know (docs/docking.md "Camera against sensor fidelity")."""
from __future__ import annotations

from tools.sensing_calibration import measure_cell


def test_near_neighbours_are_seen_every_time_and_better_than_the_sensor_model_says():
    cell = measure_cell(6.0, 25.0, trials=8, seed=1)
    assert cell["detection_rate"] == 1.0
    assert abs(cell["range_err_mean_m"]) < 0.02
    assert cell["range_err_rms_m"] < cell["model_range_sd_m"]
    assert cell["bearing_err_rms_deg"] < cell["model_bearing_sd_deg"]


def test_far_ahead_the_camera_path_loses_the_neighbour():
    cell = measure_cell(30.0, 0.0, trials=6, seed=2)
    assert cell["detection_rate"] <= 0.5
