"""`scarab preflight --config FILE`: the checklist before a boat goes on the water.
One line per check, PASS, FAIL or SKIP (cannot apply to this boat or mission; not a
failure), then a count; exit 0 when nothing failed, 1 when something did.

    config      the file loads, with the mission's own files (a formation's gains)
    autopilot   a heartbeat from the expected system id at autopilot.url
    parameters  the autopilot's parameters equal preflight.params_file
    link rate   the telemetry the mission's tick reads arrives at autopilot.stream_rate_hz
    battery     voltage and charge above preflight.min_battery_v / min_battery_pct
    clock       the boat computer's clock against the autopilot's GPS time
    camera NAME each camera delivers frames at its rate with its calibration (perception stream)
    position    a position when the mission needs one (GPS / ExternalNav, or the dock's cube)
    disk        free space where the logs go

Run it with the boat service stopped (it talks to the autopilot as a ground
station on the boat's own link), or give --connect another endpoint of the router.
"""
from __future__ import annotations

import argparse
import os
import shutil
import time
from pathlib import Path

from onboard.preflight.checks import (FAIL, PASS, SKIP, Check, autopilot_check, battery_check, camera_checks,
                                      clock_check, disk_check, link_rate_check, params_check, position_check)

GCS_SYSTEM_ID = 255


def register(subparsers) -> None:
    from onboard.cli import add_command
    parser = add_command(subparsers, "preflight", run, help="the checklist before a boat goes on the water",
                         description="Checks a boat against its config: the autopilot's system id and "
                         "parameters, link rate, position, cameras, battery, disk and clock. One line per "
                         "check; exit 1 if any fails.",
                         examples=[("scarab preflight --config /etc/scarab/boat.yaml",
                                    "check a boat before launch")])
    parser.add_argument("--config", required=True, help="the boat's configuration YAML")
    parser.add_argument("--connect", default=None, metavar="URL",
                        help="reach the autopilot here instead of autopilot.url (udpin:, udpout:, tcp:, serial)")
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the autopilot (default 10)")


def _mission_line(cfg) -> Check:
    files = ""
    gains = getattr(cfg.mission, "gains_file", None)
    if gains:
        files = f"; gains {gains} loads and gives boat {cfg.boat_id} its neighbours"
    return Check(PASS, "config", f"{cfg.source_file}: boat {cfg.boat_id}, mission {cfg.mission_type}, "
                 f"{cfg.output_mode}{files}")


def _position_need(cfg, mission_cls) -> str:
    if mission_cls.needs_estimation:
        return "gps_or_cube"
    if "LOCAL_POSITION_NED" in mission_cls.steering_telemetry or cfg.output_mode == "guided":
        return "autopilot"
    return "none"


def _params_file(cfg) -> Path | None:
    name = cfg.preflight.params_file
    if name is None:
        return None
    path = Path(name)
    return path if path.is_absolute() else Path(cfg.source_file).resolve().parent / path


def _disk(cfg) -> Check:
    from onboard.boat_log import resolve_log_path
    folder = resolve_log_path(cfg.log.path, cfg.boat_id).resolve().parent
    probe = folder
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent        # the folder may not exist yet: the boat process makes it
    try:
        free = shutil.disk_usage(probe).free
    except OSError:
        free = None
    return disk_check(str(folder), free, os.access(probe, os.W_OK), cfg.preflight.min_free_mb)


def _autopilot_checks(cfg, mission_cls, url: str, timeout_s: float) -> tuple[list[Check], dict]:
    """The checks made over the link; also what the camera checks need to know."""
    from onboard.field.param_diff import differences
    from onboard.field.param_link import LinkError, ParamLink
    from onboard.progress import ProgressLine
    from onboard.field.parm_file import ParmFileError, read_parm_file
    from onboard.link.autopilot_client import ROVER_MODES
    from onboard.preflight.probe import sample_link

    pf = cfg.preflight
    try:
        link = ParamLink(url, source_system=GCS_SYSTEM_ID, progress=ProgressLine(enabled=False))
    except LinkError as exc:
        return [Check(FAIL, "autopilot", str(exc))], {}
    try:
        try:
            found = link.wait_autopilot(timeout_s)
        except LinkError:
            found = None
        if found != cfg.autopilot.system_id:
            return [autopilot_check(url, cfg.autopilot.system_id, found, timeout_s)], {}
        wanted = {name: cfg.autopilot.stream_rate_hz for name in mission_cls.steering_telemetry}
        asked = dict(wanted, SYS_STATUS=1.0, SYSTEM_TIME=1.0, GPS_RAW_INT=2.0)
        if _position_need(cfg, mission_cls) == "autopilot":
            asked.setdefault("LOCAL_POSITION_NED", 2.0)
        sample = sample_link(link, asked, pf.sample_s)
        hb = sample.heartbeat
        mode = ROVER_MODES.get(int(hb.custom_mode), f"mode {hb.custom_mode}") if hb is not None else "mode unknown"
        checks = [autopilot_check(url, cfg.autopilot.system_id, found, timeout_s, hb, mode)]
        params_path = _params_file(cfg)
        if params_path is None:
            checks.append(params_check(None, None, 0))
        else:
            try:
                lines = read_parm_file(params_path)
                remote = link.fetch_all()
                diffs = differences(lines, {n: (p.value, p.param_type) for n, p in remote.items()})
                checks.append(params_check(str(params_path), diffs, len(lines)))
            except (ParmFileError, LinkError, OSError) as exc:
                checks.append(params_check(str(params_path), None, 0, str(exc)))
        checks.append(link_rate_check({k: sample.rate_hz(k) for k in wanted}, wanted))
        checks.append(battery_check(sample.latest.get("SYS_STATUS"), pf.min_battery_v, pf.min_battery_pct))
        utc = None if sample.utc_offset_s is None else time.time() + sample.utc_offset_s
        checks.append(clock_check(time.time(), utc, pf.max_clock_offset_s))
        return checks, {"gps": sample.latest.get("GPS_RAW_INT"),
                        "local_position": "LOCAL_POSITION_NED" in sample.counts}
    finally:
        link.close()


def checklist(cfg, connect: str | None, timeout_s: float) -> list[Check]:
    from onboard.mission.registry import mission_class
    from onboard.preflight.probe import probe_cameras

    mission_cls = mission_class(cfg.mission_type)
    url = connect or cfg.autopilot.url
    checks = [_mission_line(cfg)]
    link_checks, seen = _autopilot_checks(cfg, mission_cls, url, timeout_s)
    checks += link_checks
    need = _position_need(cfg, mission_cls)
    reads_stream = bool(mission_cls.perception_packets) or bool(cfg.preflight.cameras)
    sample = None
    if reads_stream:
        sample = probe_cameras(cfg.perception.url, cfg.preflight.sample_s, cfg.vision, cfg.boat_id,
                               detect_cube=need == "gps_or_cube")
    checks += camera_checks(sample, mission_cls.perception_packets, cfg.preflight.cameras, cfg.perception.url)
    if seen:
        cube_fixes = 0 if sample is None else sum(c.cube_fixes for c in sample.cameras.values())
        checks.append(position_check(need, seen["gps"], seen["local_position"], cube_fixes))
    else:
        checks.append(Check(SKIP, "position", "no autopilot to ask"))
    checks.append(_disk(cfg))
    return checks


def run(args: argparse.Namespace) -> int:
    from onboard.config import ConfigError, load_config
    try:
        cfg = load_config(args.config)
    except ConfigError as exc:
        print(Check(FAIL, "config", str(exc)).line())
        print("preflight: 0 passed, 1 failed (nothing else checked)")
        return 1
    print(f"preflight of boat {cfg.boat_id} ({cfg.name}), {args.config}", flush=True)
    checks = []
    for check in checklist(cfg, args.connect, args.timeout):
        checks.append(check)
        print(check.line(), flush=True)
    counts = {status: sum(c.status == status for c in checks) for status in (PASS, FAIL, SKIP)}
    print(f"preflight: {counts[PASS]} passed, {counts[FAIL]} failed, {counts[SKIP]} skipped", flush=True)
    return 1 if counts[FAIL] else 0
