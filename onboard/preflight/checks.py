"""The preflight checklist's verdicts: measurements in, one `Check` line out.
Pure: what is measured, and how, is onboard/preflight/probe.py."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

PASS, FAIL, SKIP = "PASS", "FAIL", "SKIP"
RATE_MARGIN = 0.8              # a stream or camera passes at 80 % of its asked rate
PLAUSIBLE_UTC_S = 1_704_067_200   # 2024-01-01: a boat clock before this was never set
UINT16_UNKNOWN = 65535


@dataclass(frozen=True, slots=True)
class Check:
    status: str                 # PASS, FAIL or SKIP (cannot apply here; not a failure)
    name: str
    detail: str

    def line(self) -> str:
        return f"{self.status}  {self.name:<11} {self.detail}"


@dataclass
class CameraSample:
    """What one camera delivered while the probe listened."""
    frames: int = 0
    bad_frames: int = 0
    calibration: str | None = None      # "1280x720 fx 1108" when intrinsics came with the frames
    last_error: str | None = None
    cube_fixes: int = 0


@dataclass
class PerceptionSample:
    connected: bool
    error: str | None = None
    window_s: float = 0.0
    observations: int = 0
    cameras: dict[str, CameraSample] = field(default_factory=dict)


def autopilot_check(url: str, expected_sysid: int, found_sysid: int | None, timeout_s: float,
                    heartbeat: Any = None, mode_name: str = "") -> Check:
    if found_sysid is None:
        return Check(FAIL, "autopilot", f"no heartbeat at {url} within {timeout_s:g} s")
    if found_sysid != expected_sysid:
        return Check(FAIL, "autopilot", f"the autopilot at {url} answers as system {found_sysid}, the config "
                     f"expects {expected_sysid} (autopilot.system_id; SYSID_THISMAV on the autopilot)")
    armed = bool(heartbeat is not None and heartbeat.base_mode & 128)
    return Check(PASS, "autopilot", f"system {found_sysid} answers at {url}; {mode_name}, "
                 f"{'ARMED' if armed else 'disarmed'}")


def params_check(params_file: str | None, diffs: list | None, count: int, error: str | None = None) -> Check:
    if params_file is None:
        return Check(SKIP, "parameters", "no preflight.params_file: the autopilot's parameters are not checked")
    if error is not None:
        return Check(FAIL, "parameters", f"{params_file}: {error}")
    if not diffs:
        return Check(PASS, "parameters", f"all {count} of {params_file} as on the autopilot")
    shown = "; ".join(f"{d.name} not on the autopilot" if d.unknown else
                      f"{d.name} file {d.file_value:g}, autopilot {d.autopilot_value:g}" for d in diffs[:4])
    more = f"; and {len(diffs) - 4} more" if len(diffs) > 4 else ""
    return Check(FAIL, "parameters", f"{len(diffs)} of {count} differ from {params_file}: {shown}{more} "
                 f"(scarab params diff / push)")


def link_rate_check(rates_hz: dict[str, float], wanted_hz: dict[str, float]) -> Check:
    slow = [name for name, want in wanted_hz.items() if rates_hz.get(name, 0.0) < RATE_MARGIN * want]
    text = ", ".join(f"{name} {rates_hz.get(name, 0.0):.1f} Hz (asked {want:g})" for name, want in wanted_hz.items())
    return Check(FAIL if slow else PASS, "link rate", text + (f": {', '.join(slow)} too slow" if slow else ""))


def position_check(need: str, gps: Any, local_position_seen: bool, cube_fixes: int) -> Check:
    """`need`: none, autopilot (the mission steers on LOCAL_POSITION_NED), gps_or_cube (the dock)."""
    fix = None if gps is None else int(gps.fix_type)
    gps_text = "no GPS_RAW_INT" if gps is None else f"GPS fix type {fix}, {gps.satellites_visible} satellites"
    if need == "none":
        return Check(SKIP, "position", f"the mission needs none ({gps_text})")
    if need == "autopilot":
        if local_position_seen:
            return Check(PASS, "position", f"the autopilot sends LOCAL_POSITION_NED ({gps_text})")
        return Check(FAIL, "position", f"the mission steers on the autopilot's position and it sends no "
                     f"LOCAL_POSITION_NED ({gps_text}; GPS or ExternalNav needed)")
    if fix is not None and fix >= 3:
        return Check(PASS, "position", f"{gps_text}" + (f"; {cube_fixes} cube fixes" if cube_fixes else ""))
    if cube_fixes:
        return Check(PASS, "position", f"{cube_fixes} cube fixes from the cameras ({gps_text})")
    return Check(FAIL, "position", f"neither a 3-D GPS fix ({gps_text}) nor a cube fix in the camera frames")


def battery_check(sys_status: Any, min_v: float, min_pct: float) -> Check:
    if sys_status is None:
        return Check(FAIL, "battery", "no SYS_STATUS from the autopilot")
    volts = None if sys_status.voltage_battery in (UINT16_UNKNOWN, 0) else sys_status.voltage_battery / 1000.0
    pct = None if sys_status.battery_remaining < 0 else int(sys_status.battery_remaining)
    if volts is None and pct is None:
        return Check(SKIP, "battery", "the autopilot measures no battery (BATT_MONITOR)")
    text = ", ".join(t for t in (f"{volts:.2f} V" if volts is not None else "",
                                 f"{pct} % left" if pct is not None else "") if t)
    low = [t for t, bad in ((f"below {min_v:g} V", volts is not None and volts < min_v),
                            (f"below {min_pct:g} %", pct is not None and pct < min_pct)) if bad]
    return Check(FAIL if low else PASS, "battery", text + (f": {' and '.join(low)}" if low else ""))


def disk_check(folder: str, free_bytes: int | None, writable: bool, min_mb: float) -> Check:
    if free_bytes is None:
        return Check(FAIL, "disk", f"{folder}: no such folder (log.path)")
    free_mb = free_bytes / 1e6
    if not writable:
        return Check(FAIL, "disk", f"{folder}: not writable")
    if free_mb < min_mb:
        return Check(FAIL, "disk", f"{free_mb:.0f} MB free at {folder}, below {min_mb:g} MB")
    return Check(PASS, "disk", f"{free_mb / 1000:.1f} GB free at {folder}")


def clock_check(boat_utc_s: float, autopilot_utc_s: float | None, max_offset_s: float) -> Check:
    if autopilot_utc_s is None:
        if boat_utc_s < PLAUSIBLE_UTC_S:
            return Check(FAIL, "clock", "the boat computer's clock was never set and the autopilot has no "
                         "GPS time: the logs' times will be wrong")
        return Check(PASS, "clock", "the autopilot has no GPS time; the logs carry the boat computer's clock")
    offset = boat_utc_s - autopilot_utc_s
    if abs(offset) > max_offset_s:
        return Check(FAIL, "clock", f"the boat computer's clock is {offset:+.1f} s off the autopilot's GPS time "
                     f"(more than {max_offset_s:g} s; the logs' utc_s follow the autopilot)")
    return Check(PASS, "clock", f"the boat computer's clock is {offset:+.2f} s off the autopilot's GPS time")


def camera_checks(sample: PerceptionSample | None, packets: tuple[str, ...],
                  wanted_hz: dict[str, float], url: str) -> list[Check]:
    """One line per camera the config names (or per camera seen), or one for the stream."""
    if sample is None:
        return [Check(SKIP, "cameras", "the mission reads no camera or perception stream")]
    if not sample.connected:
        return [Check(FAIL, "cameras", f"no perception stream at {url} ({sample.error})")]
    checks = []
    window = max(sample.window_s, 1e-9)
    for name, want in wanted_hz.items():
        cam = sample.cameras.get(name)
        if cam is None or cam.frames == 0:
            checks.append(Check(FAIL, f"camera {name}", f"no frames in {sample.window_s:.1f} s on {url}"))
            continue
        checks.append(_camera_line(name, cam, cam.frames / window, want))
    for name, cam in sorted(sample.cameras.items()):
        if name not in wanted_hz:
            checks.append(_camera_line(name, cam, cam.frames / window, None))
    if checks:
        return checks
    if "frame" in packets and "observations" not in packets:
        return [Check(FAIL, "cameras", f"no camera frames in {sample.window_s:.1f} s on {url}")]
    if sample.observations:
        return [Check(PASS, "perception", f"{sample.observations / window:.1f} observation packets/s on {url}")]
    return [Check(FAIL, "perception", f"nothing on {url} in {sample.window_s:.1f} s")]


def _camera_line(name: str, cam: CameraSample, rate_hz: float, want_hz: float | None) -> Check:
    if cam.calibration is None:
        return Check(FAIL, f"camera {name}", f"{cam.frames} frames but none usable: {cam.last_error}")
    text = f"{rate_hz:.1f} Hz" + (f" (wants {want_hz:g})" if want_hz else "") + f", calibrated {cam.calibration}"
    if cam.bad_frames:
        text += f", {cam.bad_frames} bad frames ({cam.last_error})"
    slow = want_hz is not None and rate_hz < RATE_MARGIN * want_hz
    return Check(FAIL if slow else PASS, f"camera {name}", text + (": too slow" if slow else ""))
