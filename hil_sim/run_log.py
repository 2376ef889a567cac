"""The simulator's structured run log: JSON lines, one record per boat per
control step plus events. Metrics and plots are computed from this file alone,
so a run can be re-analysed later. Flushed at least once per wall second so a
crash loses at most the last second.

The log writes the records it is handed; `boat_step_record` is the one place a
boat's step line is laid out, and `read_run_log` reads it back."""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import IO, Any, Sequence

from hil_sim.truth import VehicleTruth
from onboard.boat_log import read_records


class RunLog:
    FLUSH_INTERVAL_S = 1.0

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[str] = self.path.open("w", encoding="utf-8")
        self._last_flush = time.monotonic()

    def write(self, record: dict[str, Any]) -> None:
        self._file.write(json.dumps(record, separators=(",", ":")) + "\n")
        now = time.monotonic()
        if now - self._last_flush >= self.FLUSH_INTERVAL_S:
            self._file.flush()
            self._last_flush = now

    def event(self, name: str, at_sim_time_s: float, **fields: Any) -> None:
        self.write({"event": name, "t": round(at_sim_time_s, 3), **fields})

    def close(self) -> None:
        if not self._file.closed:
            self._file.flush()
            self._file.close()


def boat_step_record(t_s: float, boat_id: int, truth: VehicleTruth, thrusters: Sequence[float],
                     mode: str, armed: bool, attached: bool,
                     current_ned_mps: tuple[float, float], wind_ned_mps: tuple[float, float]
                     ) -> dict[str, Any]:
    """One boat at one control step: its truth (world NED, body velocities), its
    thruster commands in [-1, 1], its autopilot's mode and arming, whether its
    companion is attached, and the current and wind (world NED) where it is."""
    return {
        "t": round(t_s, 3),
        "boat": boat_id,
        "north_m": round(truth.north_m, 4),
        "east_m": round(truth.east_m, 4),
        "heading_rad": round(truth.heading_rad, 5),
        "surge_mps": round(truth.surge_mps, 4),
        "sway_mps": round(truth.sway_mps, 4),
        "yaw_rate_radps": round(truth.yaw_rate_radps, 5),
        "thrusters": [round(c, 4) for c in thrusters],
        "mode": mode,
        "armed": armed,
        "attached": attached,
        "current_ned_mps": [round(current_ned_mps[0], 4), round(current_ned_mps[1], 4)],
        "wind_ned_mps": [round(wind_ned_mps[0], 3), round(wind_ned_mps[1], 3)],
    }


def read_run_log(path: str | Path) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(boat step records, events). A truncated last line (crash) is skipped."""
    steps: list[dict[str, Any]] = []
    events: list[dict[str, Any]] = []
    for record in read_records(path):
        (events if "event" in record else steps).append(record)
    return steps, events
