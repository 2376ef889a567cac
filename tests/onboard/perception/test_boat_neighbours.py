"""The neighbour table (onboard/perception/neighbours.py): latest record per
neighbour, freshness, compensation of the boat's own turn since capture (of the
position and of its covariance), neighbours that vanish; and the records' wire
form (onboard/perception/record.py): what bad wire records become."""
from __future__ import annotations

import math

import pytest

import numpy as np

from onboard.perception.attitude_history import AttitudeHistory
from onboard.perception.neighbours import NeighbourTable, rotate_body, rotate_body_covariance
from onboard.perception.record import NeighbourRecord, record_from_wire, records_from_packet


def rec(j, t_ms, x, y, cov=(1e-4, 0.0, 1e-4)):
    return NeighbourRecord(neighbour_id=j, tag_id=10 * j, capture_ms=t_ms, x_fwd_m=x, y_stbd_m=y, cov_m2=cov)


def positions(records):
    return {j: (r.x_fwd_m, r.y_stbd_m) for j, r in records.items()}


def world_to_body(dn, de, heading):
    """A world NED offset seen from a boat with this heading (x fwd, y stbd)."""
    return (math.cos(heading) * dn + math.sin(heading) * de,
            -math.sin(heading) * dn + math.cos(heading) * de)


def test_latest_record_wins_and_late_old_ones_are_ignored():
    table = NeighbourTable(own_id=1)
    table.update([rec(2, 1000, 3.0, 0.0), rec(3, 1000, 0.0, 3.0)])
    table.update([rec(2, 1100, 3.1, 0.1)])
    table.update([rec(2, 1050, 9.0, 9.0)])            # arrives late, captured earlier
    fresh = table.fresh(1.1, 0.5)
    assert positions(fresh) == {2: (3.1, 0.1), 3: (0.0, 3.0)}
    assert fresh[2].cov_m2 == (1e-4, 0.0, 1e-4) and fresh[2].capture_ms == 1100


def test_own_tag_is_not_a_neighbour():
    table = NeighbourTable(own_id=4)
    table.update([rec(4, 1000, 1.0, 1.0), rec(5, 1000, 2.0, 2.0)])
    assert set(table.fresh(1.0, 0.5)) == {5}


def test_records_older_than_max_age_are_dropped_and_missing_neighbours_are_absent():
    table = NeighbourTable()
    table.update([rec(2, 1000, 3.0, 0.0), rec(3, 1000, 0.0, 3.0)])
    table.update([rec(3, 1400, 0.0, 3.2)])            # 2 is not seen after t = 1.0 s
    assert set(table.fresh(1.5, 0.5)) == {2, 3}       # age of 2 exactly 0.5 s: kept
    assert set(table.fresh(1.501, 0.5)) == {3}        # now too old: gone
    assert set(table.records()) == {3}                # and dropped from the table
    assert table.fresh(2.0, 0.5) == {}                # everyone vanished: empty, no error
    table.update([rec(2, 2000, 2.0, 0.0)])            # seen again: back
    assert positions(table.fresh(2.0, 0.5)) == {2: (2.0, 0.0)}


def test_records_from_the_future_are_used():
    """Real time: a packet can carry a capture stamp a little after the tick's
    ATTITUDE; it is the freshest thing there is."""
    table = NeighbourTable()
    table.update([rec(2, 1030, 3.0, 0.0)])
    assert positions(table.fresh(1.0, 0.5)) == {2: (3.0, 0.0)}


def test_rotation_sign_turning_to_starboard_moves_a_boat_ahead_to_port():
    x, y = rotate_body(5.0, 0.0, math.radians(90))
    assert x == pytest.approx(0.0, abs=1e-12) and y == pytest.approx(-5.0)


@pytest.mark.parametrize("turn_deg", [-170.0, -35.0, 0.0, 12.0, 90.0, 179.0])
@pytest.mark.parametrize("compass_offset_deg", [0.0, 137.0])
def test_rotation_since_capture_is_compensated_from_the_heading_history(turn_deg, compass_offset_deg):
    """A fixed neighbour is measured at capture; by the tick the boat has turned.
    The compensated record equals what the boat would measure now, whatever the
    compass's offset from north (only heading differences are used)."""
    true_then = math.radians(30.0)
    true_now = true_then + math.radians(turn_deg)
    offset = math.radians(compass_offset_deg)
    dn, de = 4.0, -2.5                                 # neighbour relative to us, world NED
    history = AttitudeHistory()
    for k, t_ms in enumerate(range(900, 1101, 50)):    # ATTITUDE at 20 Hz while turning
        frac = min(1.0, max(0.0, (t_ms - 1000) / 100.0))
        history.add(t_ms, 0.0, 0.0, math.remainder(true_then + frac * (true_now - true_then) + offset, math.tau))
    table = NeighbourTable()
    table.update([rec(2, 1000, *world_to_body(dn, de, true_then))])
    compass_now = math.remainder(true_now + offset, math.tau)
    got = table.fresh(1.1, 0.5, heading_now_rad=compass_now, headings=history)[2]
    want = world_to_body(dn, de, true_now)
    assert (got.x_fwd_m, got.y_stbd_m) == pytest.approx(want, abs=1e-9)
    assert got.capture_ms == 1000                      # still says when it was seen


def test_the_covariance_turns_with_the_record():
    """A covariance long along the line of sight to a boat dead ahead is long along
    the new line of sight after a turn: M C M^T, checked against numpy."""
    cov = (0.04, 0.0, 0.0001)                          # 0.2 m along x, 0.01 m across
    xx, xy, yy = rotate_body_covariance(cov, math.radians(90.0))
    assert (xx, xy, yy) == pytest.approx((0.0001, 0.0, 0.04), abs=1e-15)
    turn = math.radians(-33.0)
    c, s = math.cos(turn), math.sin(turn)
    m = np.array([[c, s], [-s, c]])
    full = np.array([[0.03, 0.007], [0.007, 0.01]])
    want = m @ full @ m.T
    got = rotate_body_covariance((0.03, 0.007, 0.01), turn)
    assert got == pytest.approx((want[0, 0], want[0, 1], want[1, 1]), abs=1e-15)
    history = AttitudeHistory()
    history.add(1000, 0.0, 0.0, 0.2)
    history.add(1100, 0.0, 0.0, 0.2 + turn)
    table = NeighbourTable()
    table.update([rec(2, 1000, 5.0, 0.0, cov=(0.03, 0.007, 0.01)), rec(3, 1000, 1.0, 1.0, cov=None)])
    fresh = table.fresh(1.1, 0.5, heading_now_rad=0.2 + turn, headings=history)
    assert fresh[2].cov_m2 == pytest.approx(got, abs=1e-12)
    assert fresh[3].cov_m2 is None                     # unknown stays unknown


def test_without_a_heading_history_records_are_used_as_captured():
    table = NeighbourTable()
    table.update([rec(2, 1000, 3.0, 1.0)])
    assert positions(table.fresh(1.1, 0.5, heading_now_rad=1.0, headings=None)) == {2: (3.0, 1.0)}


def test_without_a_heading_at_capture_records_are_used_as_captured():
    """The IMU was silent around the capture: no guessed turn."""
    history = AttitudeHistory(max_extrapolation_ms=200)
    history.add(1500, 0.0, 0.0, 0.0)                   # the only sample, long after the capture
    table = NeighbourTable()
    table.update([rec(2, 1000, 3.0, 1.0)])
    assert positions(table.fresh(1.5, 0.5, heading_now_rad=1.0, headings=history)) == {2: (3.0, 1.0)}


def test_wire_records_parse_and_bad_ones_are_reported_not_raised():
    header = {"type": "observations", "time_boot_ms": 12300, "records": [
        {"neighbour_id": 2, "tag_id": 20, "x_fwd_m": 3.0, "y_stbd_m": -1.0, "cov_m2": [1e-3, 0.0, 2e-3]},
        {"tag_id": 31, "x_fwd_m": 1.0, "y_stbd_m": 1.0},                       # id from the tag
        {"neighbour_id": 4, "x_fwd_m": float("nan"), "y_stbd_m": 0.0},
        {"neighbour_id": 5, "x_fwd_m": "3", "y_stbd_m": 0.0},
        {"x_fwd_m": 1.0, "y_stbd_m": 1.0},
        {"neighbour_id": 6, "x_fwd_m": 1.0, "y_stbd_m": 1.0, "cov_m2": [1.0]},
        "garbage",
    ]}
    records, problems = records_from_packet(header, offset_ms=2000)
    assert [(r.neighbour_id, r.capture_ms) for r in records] == [(2, 14300), (3, 14300)]
    assert records[0].cov_m2 == (1e-3, 0.0, 2e-3) and records[1].cov_m2 is None
    assert len(problems) == 5
    assert any("x_fwd_m is nan" in p for p in problems)
    assert any("neither neighbour_id nor tag_id" in p for p in problems)
    assert records_from_packet({"type": "observations", "records": []})[1] == [
        "observations packet without a valid time_boot_ms (None)"]
    assert records_from_packet({"time_boot_ms": 5, "records": {"a": 1}})[0] == []
    with pytest.raises(ValueError):
        record_from_wire({"neighbour_id": 0, "x_fwd_m": 1.0, "y_stbd_m": 1.0}, 0)


def test_a_record_goes_over_the_wire_and_back_rounded():
    record = NeighbourRecord(3, 1234, 3.14159265, -1.00004, (1.23456e-3, -2.5e-5, 9.87654e-4), tag_id=31)
    back = record_from_wire(record.to_wire(), 1234)
    assert back == NeighbourRecord(3, 1234, 3.1416, -1.0, (1.235e-3, -2.5e-5, 9.877e-4), tag_id=31)
    bare = NeighbourRecord(4, 10, 1.0, 2.0)                # no tag, no covariance
    assert record_from_wire(bare.to_wire(), 10) == bare
