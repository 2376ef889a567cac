"""Hazard records off the perception stream: decoding, bad entries, and the table's
age limit and rotation by the boat's own turn."""
import math

import pytest

from onboard.perception.attitude_history import AttitudeHistory
from onboard.perception.hazard import HazardRecord, HazardTable, hazards_from_packet


def test_packet_without_hazards_has_none():
    assert hazards_from_packet({"type": "observations", "time_boot_ms": 5, "records": []}) == ([], [])


def test_bad_hazard_entries_are_skipped_and_described():
    header = {"time_boot_ms": 1000, "hazards": [
        {"obstacle_id": 2, "x_fwd_m": 1.0, "y_stbd_m": -2.0},
        {"obstacle_id": 0, "x_fwd_m": 1.0, "y_stbd_m": 0.0},
        {"obstacle_id": 3, "x_fwd_m": float("nan"), "y_stbd_m": 0.0},
        {"obstacle_id": 4, "x_fwd_m": 1.0, "y_stbd_m": 0.0, "inside": "yes"},
        "rock"]}
    good, problems = hazards_from_packet(header, offset_ms=7)
    assert good == [HazardRecord(2, 1007, 1.0, -2.0, False)]
    assert [p.split(":")[0] for p in problems] == ["hazard 1", "hazard 2", "hazard 3", "hazard 4"]
    assert "obstacle_id is 0" in problems[0] and "x_fwd_m is nan" in problems[1]
    assert hazards_from_packet({"time_boot_ms": None, "hazards": []})[1][0].startswith("observations packet")
    assert "hazards is dict" in hazards_from_packet({"time_boot_ms": 1, "hazards": {}})[1][0]


def test_table_keeps_the_newest_per_obstacle_ages_them_out_and_turns_them():
    table = HazardTable()
    assert not table.ever_seen
    table.update([HazardRecord(1, 1000, 4.0, 0.0), HazardRecord(2, 1000, 0.0, 3.0)])
    table.update([HazardRecord(1, 900, 9.0, 9.0)])              # older: ignored
    assert table.ever_seen
    assert [h.x_fwd_m for h in table.fresh(1.2, 0.5)] == [4.0, 0.0]
    history = AttitudeHistory(5000)
    history.add(1000, 0.0, 0.0, 0.0)
    history.add(1300, 0.0, 0.0, math.pi / 2)
    turned = table.fresh(1.3, 0.5, math.pi / 2, history)
    # the boat turned 90 deg to starboard: what was dead ahead is now to port
    assert (turned[0].x_fwd_m, turned[0].y_stbd_m) == pytest.approx((0.0, -4.0))
    assert table.fresh(1.6, 0.5) == ()


def test_the_obstacles_ends_are_read_checked_and_turned_with_the_boat():
    header = {"time_boot_ms": 1000, "hazards": [
        {"obstacle_id": 1, "x_fwd_m": 4.0, "y_stbd_m": 0.0, "ends": [[4.0, -3.0], [4.0, 5.0]]},
        {"obstacle_id": 2, "x_fwd_m": 1.0, "y_stbd_m": 0.0, "ends": [[1.0, 2.0]]},
        {"obstacle_id": 3, "x_fwd_m": 1.0, "y_stbd_m": 0.0, "ends": [[1.0, 2.0], [1.0, "inf"]]}]}
    good, problems = hazards_from_packet(header)
    assert good == [HazardRecord(1, 1000, 4.0, 0.0, False, ((4.0, -3.0), (4.0, 5.0)))]
    assert [p.split(":")[0] for p in problems] == ["hazard 1", "hazard 2"] and "ends is" in problems[0]
    assert good[0].to_wire()["ends"] == [[4.0, -3.0], [4.0, 5.0]]
    assert "ends" not in HazardRecord(1, 0, 1.0, 0.0).to_wire()
    table = HazardTable()
    table.update(good)
    history = AttitudeHistory(5000)
    history.add(1000, 0.0, 0.0, 0.0)
    history.add(1300, 0.0, 0.0, math.pi / 2)
    (turned,) = table.fresh(1.3, 0.5, math.pi / 2, history)
    # a quarter turn to starboard: ahead goes to port, port goes astern
    assert [pytest.approx(end) for end in ((-3.0, -4.0), (5.0, -4.0))] == list(turned.ends)
