"""Does each configured camera deliver frames at its rate, at its calibrated
size? For preflight (and for a person at the boat): open every camera of the
boat config's `cameras:`, read for a few seconds, and say per camera what came.

    results = check_cameras(cfg.cameras, seconds=3.0)
    for r in results: print(r.line())          # r.ok, r.frames, r.rate_hz, r.problem

Synchronous, no event loop: it runs before the boat process or beside a
stopped one (a V4L2 device has one reader at a time).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from onboard.perception.camera_config import CameraSetup
from onboard.perception.capture import CameraOpenError, make_reader
from onboard.perception.frame import FrameError, check_gray8

# A camera giving less than this share of its configured rate fails the check.
MIN_RATE_SHARE = 0.8


@dataclass(frozen=True)
class CameraCheck:
    name: str
    ok: bool
    frames: int
    rate_hz: float | None             # measured; None when fewer than two frames came
    expected_rate_hz: float | None
    calibration: str | None
    problem: str | None = None

    def line(self) -> str:
        rate = "no rate" if self.rate_hz is None else f"{self.rate_hz:.1f} Hz"
        want = "" if not self.expected_rate_hz else f" (configured {self.expected_rate_hz:g} Hz)"
        cal = f", calibration {self.calibration}" if self.calibration else ""
        head = f"camera {self.name}: {'ok' if self.ok else 'FAIL'}: {self.frames} frames, {rate}{want}{cal}"
        return head + (f": {self.problem}" if self.problem else "")


def check_camera(setup: CameraSetup, seconds: float = 3.0) -> CameraCheck:
    expected = setup.settings.rate_hz or None
    reader = make_reader(setup.source, setup.settings, camera_name=setup.name)

    def result(ok: bool, frames: int, rate: float | None, problem: str | None) -> CameraCheck:
        return CameraCheck(setup.name, ok, frames, rate, expected, setup.calibration_file, problem)
    try:
        reader.open()
    except (CameraOpenError, OSError) as exc:
        return result(False, 0, None, str(exc))
    times: list[float] = []
    problem = None
    try:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                raw = reader.read()
            except FrameError as exc:
                problem = str(exc)
                continue
            except CameraOpenError as exc:
                problem = str(exc)
                break
            if raw is None:
                break
            camera = setup.camera or raw.camera
            try:
                check_gray8(raw.image, camera)
            except FrameError as exc:
                return result(False, len(times), None, str(exc))
            times.append(raw.mono_s)
    finally:
        reader.close()
    rate = (len(times) - 1) / (times[-1] - times[0]) if len(times) >= 2 and times[-1] > times[0] else None
    if not times:
        return result(False, 0, None, problem or "no frames")
    if setup.source.live and expected and (rate is None or rate < MIN_RATE_SHARE * expected):
        return result(False, len(times), rate, problem or f"below {MIN_RATE_SHARE:.0%} of the configured rate")
    return result(True, len(times), rate, problem)


def check_cameras(setups: tuple[CameraSetup, ...], seconds: float = 3.0) -> list[CameraCheck]:
    """Every camera in turn (the calibrations were loaded with the config)."""
    return [check_camera(s, seconds) for s in setups]
