"""What the dock mission tells its log about a lost GPS fix and the hold it
causes (docs/faults.md "A lost GPS"). Pure: fed the tick's time, the time of the
last GNSS fix and the guidance phase before and after the tick; it gives back
the events to write.

- `position_coasting`: fixes had been coming and none has for `lost_after_s`;
  the EKF coasts on the IMU (and on the cube, if a camera sees it) and its
  covariance grows.
- `position_uncertain_hold`: the guidance left `approach` or `hold` for
  `reacquire` (the estimate's 1-sigma passed `lost_sigma_m`): the boat stops
  and points its bow where the cube should be.
- `position_regained`: the first fix after coasting.
- `dock_resumed`: the guidance left that `reacquire` for `approach` or `hold`
  (the 1-sigma came back under `localised_sigma_m`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

DRIVING_PHASES = ("approach", "hold")


@dataclass(frozen=True, slots=True)
class DockEvent:
    event: str
    message: str
    fields: dict[str, Any] = field(default_factory=dict)


class DockFixWatch:
    def __init__(self, lost_after_s: float):
        if not lost_after_s > 0:
            raise ValueError(f"lost_after_s: expected a time > 0, got {lost_after_s!r}")
        self.lost_after_s = lost_after_s
        self._coasting_since_s: float | None = None    # the last fix before the gap
        self._held_since_s: float | None = None

    @property
    def coasting(self) -> bool:
        return self._coasting_since_s is not None

    def step(self, now_s: float, last_fix_s: float | None, phase_before: str, phase_after: str,
             sigma_m: float | None) -> list[DockEvent]:
        out: list[DockEvent] = []
        if self._coasting_since_s is not None and last_fix_s is not None and last_fix_s > self._coasting_since_s:
            lost_s = last_fix_s - self._coasting_since_s
            out.append(DockEvent("position_regained", f"GPS fix back after {lost_s:.1f} s without",
                                 {"lost_s": lost_s, "sigma_m": sigma_m}))
            self._coasting_since_s = None
        elif (self._coasting_since_s is None and last_fix_s is not None
              and now_s - last_fix_s > self.lost_after_s):
            self._coasting_since_s = last_fix_s
            out.append(DockEvent("position_coasting", f"no GPS fix for {now_s - last_fix_s:.1f} s: the EKF "
                                 "coasts on the IMU and whatever cube fixes come, its covariance growing",
                                 {"sigma_m": sigma_m}))
        if phase_after == "reacquire" and phase_before in DRIVING_PHASES:
            self._held_since_s = now_s
            out.append(DockEvent("position_uncertain_hold", f"position 1-sigma {sigma_m:.1f} m: stopped, "
                                 "bow towards the cube, until the estimate is good again", {"sigma_m": sigma_m}))
        elif self._held_since_s is not None and phase_after in DRIVING_PHASES:
            held_s = now_s - self._held_since_s
            out.append(DockEvent("dock_resumed", f"position 1-sigma {sigma_m:.2f} m after {held_s:.1f} s "
                                 f"stopped: {phase_after} again", {"sigma_m": sigma_m, "held_s": held_s}))
            self._held_since_s = None
        return out
