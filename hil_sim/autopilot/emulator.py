"""Thin shell around AutopilotCore: one non-blocking UDP socket, MAVLink 2 framing
with pymavlink's encoder/parser on raw bytes, and the peer list. Prints nothing.

The socket is bound to listen_host:listen_port; every address that sends a whole
MAVLink frame (good CRC, signed or not) becomes a peer and receives all telemetry (like ArduPilot SITL's UDP
server port answering its clients). Peers are bounded and expire: at most
`MAX_PEERS`, the one heard longest ago giving way to a new one, and one silent for
`PEER_TIMEOUT_S` of sim time is dropped, so one-shot source ports (a probe, a
scan, a flood of junk) never pile up as telemetry destinations. With `serial_link` the autopilot also has a serial port,
a pseudo-terminal behind that symlink (pty_port.py), which gets the same
telemetry and whose input is one more MAVLink byte stream; `fileno()` is then an
epoll descriptor over both, so a caller's select() still watches one descriptor
per autopilot, whatever the pty does. A link delay (`set_link_delay`, in sim time)
holds the boat's messages before the core acts on them and the autopilot's
datagrams before they leave (link_delay.py).
"""
from __future__ import annotations

import errno
import select
import socket
import struct
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mav

from ..truth import VehicleTruth
from .link_delay import DelayLine
from .params import ParamTable, default_params_path
from .protocol import COMMAND_MESSAGES, COMPANION_COMPID, AutopilotCore
from .pty_port import PtyPort
from .signing import EmulatorSigning
from .telemetry import GPS_EPOCH_AT_BOOT_US

_MAX_DATAGRAM = 65535


def _whole_frame(msg) -> bool:
    """A MAVLink frame with a good CRC: a message, or one refused only for its
    signature (such a sender is answered, as SITL's UDP port answers it, and gets
    telemetry it can read but no obedience)."""
    return msg.get_type() != "BAD_DATA" or msg.reason == "Invalid signature"


class AutopilotEmulator:
    """One emulated ArduPilot Rover (boat) reachable over MAVLink 2 / UDP."""

    def __init__(self, boat_id: int = 1, listen_host: str = "127.0.0.1", listen_port: int = 14550,
                 params_file: str | Path | None = None, home_lat_deg: float = 0.0,
                 home_lon_deg: float = 0.0, home_alt_m: float = 0.0, gps_enabled: bool = True,
                 seed: int = 0, signing_key: bytes | None = None,
                 serial_link: str | Path | None = None) -> None:
        if not isinstance(boat_id, int) or not 1 <= boat_id <= 255:
            raise ValueError(f"boat_id must be an integer 1..255 (it is the MAVLink system id), got {boat_id!r}")
        if not -90.0 <= home_lat_deg <= 90.0 or not -180.0 <= home_lon_deg <= 180.0:
            raise ValueError(f"home lat/lon out of range: {home_lat_deg}, {home_lon_deg}")
        self.boat_id = boat_id
        self.params = ParamTable()
        # The packaged SITL parameters first, then the scenario's file over them: a
        # scenario names only what it changes (a GPS model, a failsafe), as a GCS
        # loads a partial .parm onto a configured autopilot.
        self.params.load_file(default_params_path())
        if params_file is not None:
            self.params.load_file(params_file)
        # the boat id is the system id; the companion computer (same sysid, compid 191)
        # is the GCS whose RC overrides are accepted, so SYSID_MYGCS follows the boat id
        # unless the params file sets it explicitly
        self.params.set("SYSID_THISMAV", boat_id)
        if "SYSID_MYGCS" not in self.params.names_from_files:
            self.params.set("SYSID_MYGCS", boat_id)
        self.params.set("SIM_GPS_DISABLE", 0 if gps_enabled else 1)
        self._gps_fitted = gps_enabled
        self.core = AutopilotCore(self.params, home_lat_deg, home_lon_deg, home_alt_m, seed=seed)
        self._mav = mav.MAVLink(None, srcSystem=boat_id, srcComponent=1)
        self._mav.robust_parsing = True
        # MAVLink 2 signing, as if SETUP_SIGNING had set signing_key (signing.py)
        self.signing = EmulatorSigning(GPS_EPOCH_AT_BOOT_US / 1e6, signing_key)
        self.signing.attach(self._mav)
        self._parsers: dict[tuple[str, int], mav.MAVLink] = {}
        self.peers: list[tuple[str, int]] = []
        self._peer_heard_s: dict[tuple[str, int], float] = {}
        self._link_down = False
        self._inbound = DelayLine()      # parsed messages from the boat, waiting their delay
        self._outbound = DelayLine()     # datagrams to the boat, waiting their delay
        self._lost_in_flight = {"all": 0, "commands": 0}   # companion messages a delay change lost
        self.delivered_s: float | None = None   # sim time of the latest datagram sent
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((listen_host, listen_port))
        except OSError as exc:
            self._sock.close()
            raise OSError(exc.errno, f"boat {boat_id} autopilot: cannot bind udp "
                                     f"{listen_host}:{listen_port}: {exc.strerror}") from None
        self._sock.setblocking(False)
        self.listen_address = self._sock.getsockname()
        self.now_s = 0.0
        self.pack_errors = 0
        self.serial: PtyPort | None = None
        self._poll: select.epoll | None = None
        if serial_link is not None:
            try:
                self.serial = PtyPort(serial_link, boat_id)
            except OSError:
                self._sock.close()
                raise
            self.signing.attach(self.serial.parser)
            self._poll = select.epoll()
            self._poll.register(self._sock.fileno(), select.EPOLLIN)
            self._poll.register(self.serial.master, select.EPOLLIN)

    # --- runner API
    def fileno(self) -> int:
        return self._sock.fileno() if self._poll is None else self._poll.fileno()

    def set_serial_present(self, present: bool) -> None:
        """Plug the serial port in or pull it out (a new pty each time it returns)."""
        port = self.serial
        if port is None or port.present == present:
            return
        if present:
            port.appear()
            self.signing.attach(port.parser)
            self._poll.register(port.master, select.EPOLLIN)
        else:
            self._poll.unregister(port.master)
            port.vanish()

    def handle_incoming(self, now_s: float) -> int:
        """Drain the socket without blocking and process every message; returns the
        number of datagrams read."""
        self.now_s = max(self.now_s, now_s)
        count = 0
        while True:
            try:
                data, addr = self._sock.recvfrom(_MAX_DATAGRAM)
            except BlockingIOError:
                break
            except OSError as exc:
                if exc.errno in (errno.ECONNREFUSED, errno.ECONNRESET):
                    continue   # ICMP from a peer that went away
                raise
            count += 1
            if self._link_down:
                continue
            parser = self._parsers.get(addr)
            if parser is None:
                parser = mav.MAVLink(None, srcSystem=self.boat_id, srcComponent=1)
                parser.robust_parsing = True
                self.signing.attach(parser)
            try:
                msgs = parser.parse_buffer(data) or []
            except mav.MAVError:
                msgs = []
            if any(_whole_frame(m) for m in msgs):
                self._heard_peer(addr, parser)
            for msg in msgs:
                if msg.get_type() == "SETUP_SIGNING":
                    self.signing.handle_setup_signing(msg, self.boat_id)
                    continue
                self._take_in(msg)
        if self.serial is not None:
            count += self._read_serial()
        self._expire_peers()
        self._send(self.core.take_outbox())
        return count

    # A boat, a ground station and a few tools; more at once is a scan or a flood.
    MAX_PEERS = 16
    # Every client the emulator serves sends at least a heartbeat a second.
    PEER_TIMEOUT_S = 30.0

    def _heard_peer(self, addr: tuple[str, int], parser) -> None:
        self._peer_heard_s[addr] = self.now_s
        if addr in self._parsers:
            return
        if len(self.peers) >= self.MAX_PEERS:
            self._drop_peer(min(self.peers, key=self._peer_heard_s.__getitem__))
        self.peers.append(addr)
        self._parsers[addr] = parser

    def _drop_peer(self, addr: tuple[str, int]) -> None:
        self.peers.remove(addr)
        del self._parsers[addr]
        del self._peer_heard_s[addr]

    def _expire_peers(self) -> None:
        for addr in [a for a in self.peers if self.now_s - self._peer_heard_s[a] > self.PEER_TIMEOUT_S]:
            self._drop_peer(addr)

    def _read_serial(self) -> int:
        reads = 0
        while True:
            data = self.serial.read()
            if data is None:
                return reads
            reads += 1
            if self._link_down:
                continue
            try:
                msgs = self.serial.parser.parse_buffer(data) or []
            except mav.MAVError:
                msgs = []
            for msg in msgs:
                if msg.get_type() == "SETUP_SIGNING":
                    self.signing.handle_setup_signing(msg, self.boat_id)
                    continue
                self._take_in(msg)

    def _take_in(self, msg) -> None:
        """A message from the link: acted on now, or after the link's delay."""
        if self._inbound.active:
            self._inbound.hold(self.now_s, msg)
        else:
            self.core.handle_message(msg, self.now_s)

    def _release_inbound(self) -> None:
        if self._inbound:
            due = self._inbound.due(self.now_s)
            for msg in due:
                self.core.handle_message(msg, self.now_s)
            if due:
                self._send(self.core.take_outbox())

    def update(self, now_s: float, dt_s: float, truth: VehicleTruth) -> list[int]:
        self.now_s = max(self.now_s, now_s)
        self._release_inbound()
        return self.core.update(now_s, dt_s, truth)

    def send_due_telemetry(self, now_s: float, truth: VehicleTruth | None = None) -> None:
        self.now_s = max(self.now_s, now_s)
        if self._outbound:
            self._transmit([d for datagrams in self._outbound.due(self.now_s) for d in datagrams])
        self._send(self.core.due_telemetry(now_s, truth))

    @staticmethod
    def _companion(msgs, kind: str) -> int:
        """How many of msgs are from the companion (all, or control commands only)."""
        return sum(1 for msg in msgs if msg.get_srcComponent() == COMPANION_COMPID
                   and (kind == "all" or msg.get_type() in COMMAND_MESSAGES))

    def _sent_by_companion(self, kind: str) -> int:
        """What the companion sent that was not handled: in flight on a delayed link,
        or lost in flight when its delay changed."""
        in_flight = self._companion(self._inbound, kind) if self._inbound else 0
        return in_flight + self._lost_in_flight[kind]

    @property
    def companion_message_count(self) -> int:
        """Messages from compid 191 (those a delayed link holds or lost count: they were sent)."""
        return self.core.companion_message_count + self._sent_by_companion("all")

    @property
    def companion_command_count(self) -> int:
        """Control commands (RC override, manual control, guided targets) from compid
        191, with those a delayed link holds or lost: under lockstep a boat has
        answered its step when its command has left, whatever the link does with it."""
        return self.core.companion_command_count + self._sent_by_companion("commands")

    def set_link_down(self, down: bool) -> None:
        self._link_down = bool(down)

    def set_link_delay(self, from_s: float, delay_s: float) -> None:
        """Hold every message that enters the link from from_s on, both ways, for
        delay_s of sim time (0: none); a shorter delay loses what would come with
        or after them (link_delay.py)."""
        lost = self._inbound.set_delay(from_s, delay_s)
        if lost:
            for kind in self._lost_in_flight:
                self._lost_in_flight[kind] += self._companion(lost, kind)
        self._outbound.set_delay(from_s, delay_s)

    @property
    def link_delay_s(self) -> float:
        return self._inbound.delay_s

    def set_gps_lost(self, lost: bool) -> None:
        """Lose or regain the GPS fix, as SITL does when SIM_GPS_DISABLE is set (a boat
        with no GPS fitted has none to regain)."""
        disable = 1 if lost or not self._gps_fitted else 0
        if self.params.get_int("SIM_GPS_DISABLE") != disable:
            self.params.set("SIM_GPS_DISABLE", disable)

    @property
    def link_down(self) -> bool:
        return self._link_down

    @property
    def mode_name(self) -> str:
        return self.core.vehicle.mode_name

    @property
    def armed(self) -> bool:
        return self.core.vehicle.armed

    def close(self) -> None:
        self._sock.close()
        if self.serial is not None:
            self.serial.close()
            self._poll.close()

    def __enter__(self) -> "AutopilotEmulator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- internals
    # Messages of one instant share datagrams up to this size, as ArduPilot's
    # UDP links batch their writes: a boat then sees an instant's attitude and
    # position together, however the simulator process is scheduled.
    MAX_DATAGRAM_BYTES = 1400

    def _send(self, msgs: list) -> None:
        serial = self.serial if self.serial is not None and self.serial.present else None
        if self._link_down or not (self.peers or serial) or not msgs:
            return
        datagrams = self._pack(msgs)
        if self._outbound.active:
            self._outbound.hold(self.now_s, datagrams)
        else:
            self._transmit(datagrams)

    def _pack(self, msgs: list) -> list[bytes]:
        datagrams: list[bytes] = []
        current = bytearray()
        for m in msgs:
            try:
                buf = m.pack(self._mav)
            except (struct.error, ValueError, TypeError):
                self.pack_errors += 1   # a field out of range: drop the message, keep running
                continue
            if current and len(current) + len(buf) > self.MAX_DATAGRAM_BYTES:
                datagrams.append(bytes(current))
                current.clear()
            current.extend(buf)
        if current:
            datagrams.append(bytes(current))
        return datagrams

    def _transmit(self, datagrams: list[bytes]) -> None:
        serial = self.serial if self.serial is not None and self.serial.present else None
        if self._link_down or not datagrams:
            return
        self.delivered_s = self.now_s
        for datagram in datagrams:
            for peer in self.peers:
                try:
                    self._sock.sendto(datagram, peer)
                except OSError:
                    pass   # a full buffer or vanished peer drops the datagram, like UDP does
            if serial is not None:
                serial.write(datagram)
