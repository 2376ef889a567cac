"""The parameter protocol with a real autopilot over pymavlink, as a ground station.

Blocking and single-threaded on purpose: this is a command-line tool, not the boat
process. It says it is a GCS (HEARTBEAT type GCS from its own system id, 255 unless
told otherwise) once a second while it works, so an autopilot that only talks to
peers it has heard (ArduPilot's UDP ports, mavlink-router) answers it.

ArduPilot's rules it relies on (libraries/GCS_MAVLink/GCS_Param.cpp):
- PARAM_REQUEST_LIST streams every parameter as PARAM_VALUE with its index and the
  count; a slow link drops some, so the missing indices are asked for one by one
  with PARAM_REQUEST_READ (by index).
- PARAM_SET of a known name is answered with the stored value (PARAM_VALUE, index -1
  on the wire as 65535); an unknown name is dropped without a reply.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

from onboard.link.endpoint import parse_endpoint, pymavlink_device
from onboard.progress import ProgressLine

GCS_HEARTBEAT_PERIOD_S = 1.0


class LinkError(Exception):
    """The autopilot link failed (bad connection string, no autopilot, lost
    parameters); one-line message."""


def parse_connect(text: str) -> tuple[str, int]:
    """A --connect string checked before pymavlink sees it (pymavlink would take a
    typo for a log file to replay, or a serial device to open): the forms of
    `autopilot.url` (onboard/link/endpoint.py), as pymavlink's (device, baud)."""
    try:
        return pymavlink_device(parse_endpoint(text))
    except ValueError as exc:
        raise LinkError(f"--connect {text!r}: {exc}") from None


@dataclass(frozen=True, slots=True)
class RemoteParam:
    name: str
    value: float
    param_type: int
    index: int


class ParamLink:
    def __init__(self, connect: str, source_system: int = 255, source_component: int = 190,
                 target_system: int | None = None, progress: ProgressLine | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        from pymavlink import mavutil
        self._mavutil = mavutil
        device, baud = parse_connect(connect)
        if not 1 <= source_system <= 255:
            raise LinkError(f"--source-system must be 1..255, got {source_system}")
        try:
            self.conn = mavutil.mavlink_connection(device, baud=baud,
                                                   source_system=source_system,
                                                   source_component=source_component,
                                                   dialect="ardupilotmega", autoreconnect=False)
        except Exception as exc:   # pymavlink raises OSError, SerialException, ... by transport
            raise LinkError(f"--connect {connect}: cannot open ({exc})") from None
        self.connect = connect
        self.target_system = target_system
        self.target_component = 1
        self.progress = progress or ProgressLine()
        self.clock = clock
        self._last_heartbeat_s = -1e9
        self.values: dict[str, RemoteParam] = {}

    def close(self) -> None:
        self.conn.close()

    # ------------------------------------------------------------------ plumbing
    def _heartbeat_if_due(self) -> None:
        now = self.clock()
        if now - self._last_heartbeat_s >= GCS_HEARTBEAT_PERIOD_S:
            self._last_heartbeat_s = now
            m = self._mavutil.mavlink
            self.conn.mav.heartbeat_send(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def _recv(self, types: list[str], until_s: float):
        """Next message of one of `types` from the target before `until_s`, else None."""
        while True:
            self._heartbeat_if_due()
            left = until_s - self.clock()
            if left <= 0:
                return None
            msg = self.conn.recv_match(type=types, blocking=True, timeout=min(left, 0.2))
            if msg is None:
                continue
            if self.target_system is not None and msg.get_srcSystem() != self.target_system:
                continue
            if msg.get_type() == "HEARTBEAT" or msg.get_srcComponent() == self.target_component:
                return msg

    def messages(self, until_s: float):
        """Every message from the target system until `until_s` (this link's clock),
        saying we are here once a second meanwhile."""
        while True:
            self._heartbeat_if_due()
            left = until_s - self.clock()
            if left <= 0:
                return
            msg = self.conn.recv_match(blocking=True, timeout=min(left, 0.2))
            if msg is not None and msg.get_type() != "BAD_DATA" and (
                    self.target_system is None or msg.get_srcSystem() == self.target_system):
                yield msg

    def wait_autopilot(self, timeout_s: float = 10.0) -> int:
        """The system id of the autopilot (the first one heard, or --target-system)."""
        m = self._mavutil.mavlink
        deadline = self.clock() + timeout_s
        while True:
            hb = self._recv(["HEARTBEAT"], deadline)
            if hb is None:
                raise LinkError(f"no autopilot heartbeat on {self.connect} within {timeout_s:g} s")
            if hb.autopilot != m.MAV_AUTOPILOT_INVALID and hb.type != m.MAV_TYPE_GCS:
                self.target_system = hb.get_srcSystem()
                self.target_component = hb.get_srcComponent()
                return self.target_system

    def _note(self, msg) -> RemoteParam:
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode("ascii", "replace")
        p = RemoteParam(name.rstrip("\x00"), float(msg.param_value), int(msg.param_type), int(msg.param_index))
        self.values[p.name] = p
        return p

    # ------------------------------------------------------------------ reading
    def fetch_all(self, idle_s: float = 1.0, rounds: int = 5) -> dict[str, RemoteParam]:
        """Every parameter of the autopilot, by name."""
        by_index: dict[int, RemoteParam] = {}
        count: int | None = None
        self.conn.mav.param_request_list_send(self.target_system, self.target_component)
        missing: list[int] = []
        for round_no in range(rounds + 1):
            deadline = self.clock() + (3 * idle_s if round_no == 0 else idle_s)
            while True:
                msg = self._recv(["PARAM_VALUE"], deadline)
                if msg is None:
                    break
                p = self._note(msg)
                count = int(msg.param_count)
                if 0 <= p.index < count and p.index not in by_index:
                    by_index[p.index] = p
                    self.progress.update(f"reading parameters {len(by_index)}/{count}", force=len(by_index) == count)
                    if len(by_index) == count:
                        self.progress.finish()
                        return {q.name: q for q in by_index.values()}
                deadline = max(deadline, self.clock() + idle_s)
            if count is None:
                if round_no == rounds:
                    break
                self.conn.mav.param_request_list_send(self.target_system, self.target_component)
                continue
            missing = [i for i in range(count) if i not in by_index]
            if round_no < rounds:
                for i in missing:
                    self.conn.mav.param_request_read_send(self.target_system, self.target_component, b"", i)
        self.progress.finish()
        if count is None:
            raise LinkError(f"the autopilot on {self.connect} sent no parameters")
        raise LinkError(f"{len(missing)} of {count} parameters never arrived after {rounds} retries "
                        f"(first missing index {missing[0]})")

    def read(self, name: str, timeout_s: float = 1.0, attempts: int = 3) -> RemoteParam | None:
        """One parameter by name, None when the autopilot does not answer (ArduPilot
        does not answer for a name it does not have)."""
        for _ in range(attempts):
            self.conn.mav.param_request_read_send(self.target_system, self.target_component,
                                                  name.encode("ascii"), -1)
            p = self._wait_value(name, self.clock() + timeout_s)
            if p is not None:
                return p
        return None

    def _wait_value(self, name: str, until_s: float) -> RemoteParam | None:
        while True:
            msg = self._recv(["PARAM_VALUE"], until_s)
            if msg is None:
                return None
            p = self._note(msg)
            if p.name == name:
                return p

    # ------------------------------------------------------------------ writing
    def set(self, name: str, value: float, param_type: int, timeout_s: float = 1.0,
            attempts: int = 3) -> RemoteParam | None:
        """PARAM_SET, then the value read back by name; None when never answered."""
        for _ in range(attempts):
            self.conn.mav.param_set_send(self.target_system, self.target_component,
                                         name.encode("ascii"), value, param_type)
            if self._wait_value(name, self.clock() + timeout_s) is not None:
                return self.read(name, timeout_s, attempts)
        return None
