"""`scarab bench tags --quick` end to end: the table and DIR/tags.json."""
from __future__ import annotations

import json

from hil_sim.bench_tags import DETECTORS, RANGES_M, VIEW_ANGLES_DEG, bench_tags_command

KEYS = {"detector", "range_m", "view_angle_deg", "detection_rate", "range_error_median_pct",
        "range_error_p90_pct", "boat_position_error_median_m", "boat_position_error_p90_m", "ms_per_frame"}


def test_quick_bench_writes_every_cell(tmp_path, capsys):
    assert bench_tags_command(str(tmp_path / "out"), quick=True) == 0
    rows = json.loads((tmp_path / "out" / "tags.json").read_text())
    assert len(rows) == len(DETECTORS) * len(RANGES_M) * len(VIEW_ANGLES_DEG)
    cells = {(r["detector"], r["range_m"], r["view_angle_deg"]) for r in rows}
    assert cells == {(d, r, v) for d in DETECTORS for r in RANGES_M for v in VIEW_ANGLES_DEG}
    for row in rows:
        assert KEYS <= set(row)
        assert 0.0 <= row["detection_rate"] <= 1.0 and row["ms_per_frame"] > 0.0
    near = [r for r in rows if r["detector"] == "apriltag3" and r["range_m"] == 10.0]
    assert all(r["detection_rate"] == 1.0 and r["range_error_median_pct"] < 1.0 for r in near)
    assert json.loads((tmp_path / "out" / "tags_decimate.json").read_text())
    out = capsys.readouterr().out
    assert "apriltag3" in out and "aruco" in out and "tags.json" in out


def test_unwritable_output_is_a_clean_failure(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert bench_tags_command(str(blocker / "sub"), quick=True) == 1
    assert "cannot create" in capsys.readouterr().err
