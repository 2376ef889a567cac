"""The `preflight:` section: what `scarab preflight` expects of this boat.
Read by onboard/config_reader.py; used only by the preflight command."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from onboard.config_reader import FieldError, setting


@dataclass(frozen=True, slots=True)
class PreflightConfig:
    # the boat's field parameter file (`scarab params render`); absent: that line is skipped
    params_file: str | None = setting(None)
    sample_s: float = setting(3.0, gt=0, le=60)        # how long to watch the link and the cameras
    min_battery_v: float = setting(0.0, ge=0)          # 0: any voltage the autopilot reports
    min_battery_pct: float = setting(30.0, ge=0, le=100)
    min_free_mb: float = setting(500.0, ge=0)          # free space where the logs go
    max_clock_offset_s: float = setting(5.0, gt=0)     # boat clock against the autopilot's UTC
    # the cameras the boat must see, name -> frames per second; empty: whatever comes
    cameras: dict = field(default_factory=dict)

    def __post_init__(self):
        for name, rate in self.cameras.items():
            if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate) or rate <= 0:
                raise FieldError(f"cameras.{name}", f"expected frames per second > 0, got {rate!r}")
