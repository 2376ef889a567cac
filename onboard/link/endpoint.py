"""Where the autopilot is: the connection strings of the MAVLink ecosystem, parsed
into a typed endpoint. Pure: no sockets, no files opened.

Accepted, as MAVSDK, MAVProxy and pymavlink spell them:

  udpout:HOST:PORT   udpout://HOST:PORT   we send first to HOST:PORT and take the
                                          replies (the emulator; a mavlink-router
                                          UDP server endpoint)
  udpin:HOST:PORT    udpin://HOST:PORT    we listen on HOST:PORT (empty host or
  udp:HOST:PORT      udp://HOST:PORT      0.0.0.0: every interface) and answer the
                                          autopilot we hear
  tcp:HOST:PORT      tcp://HOST:PORT      we connect to a TCP server (SITL's 5760,
  tcpout:HOST:PORT   tcpout://HOST:PORT   mavlink-router, a serial-to-TCP bridge)
  serial:///dev/ttyAMA0:921600            a serial device at a baud rate
  serial:/dev/ttyAMA0:921600
  /dev/ttyACM0,115200                     MAVProxy's spelling
  /dev/serial/by-id/usb-...-if00          a device path alone: 115200 baud

A serial path is absolute or starts with ./ or ../; the baud rate, when given,
must be one the Linux termios interface names. Without one it is 115200,
pymavlink's default and so that of `scarab params --connect` (MAVSDK and
MAVProxy default to 57600); a USB CDC-ACM autopilot ignores it, a UART must
match the autopilot's SERIALn_BAUD.
"""
from __future__ import annotations

from dataclasses import dataclass

from onboard.endpoints import parse_port

DEFAULT_BAUD = 115200

# The rates termios offers on Linux (Bnnn constants); others would need the
# BOTHER ioctl, which no flight controller setting requires.
STANDARD_BAUDS = (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000,
                  576000, 921600, 1000000, 1152000, 1500000, 2000000, 2500000, 3000000, 3500000,
                  4000000)

EXPECTED_FORMS = ("udpout:HOST:PORT, udpin:HOST:PORT (udp:, udpin://, udpout://), "
                  "tcp:HOST:PORT (tcp://, tcpout:), serial:///dev/DEVICE:BAUD or /dev/DEVICE,BAUD")


@dataclass(frozen=True, slots=True)
class UdpEndpoint:
    listen: bool          # True: udpin (we bind HOST:PORT); False: udpout (we send to it)
    host: str
    port: int

    @property
    def scheme(self) -> str:
        return "udpin" if self.listen else "udpout"

    def describe(self) -> str:
        return f"{self.scheme}:{self.host}:{self.port}"


@dataclass(frozen=True, slots=True)
class TcpEndpoint:
    host: str
    port: int

    def describe(self) -> str:
        return f"tcp:{self.host}:{self.port}"


@dataclass(frozen=True, slots=True)
class SerialEndpoint:
    device: str
    baud: int

    def describe(self) -> str:
        return f"serial {self.device} at {self.baud} baud"


Endpoint = UdpEndpoint | TcpEndpoint | SerialEndpoint

_UDP_SCHEMES = {"udpout": False, "udpin": True, "udp": True}
_TCP_SCHEMES = ("tcp", "tcpout")
_UNSUPPORTED = {
    "tcpin": "the boat connects to the autopilot's TCP server; use tcp:HOST:PORT",
    "tcp-l": "the boat connects to the autopilot's TCP server; use tcp:HOST:PORT",
    "udpbcast": "broadcast is not supported; use udpout:HOST:PORT or udpin:HOST:PORT",
    "serial-hwfc": "hardware flow control is not supported; use serial:///dev/DEVICE:BAUD",
    "serial_flowcontrol": "hardware flow control is not supported; use serial:///dev/DEVICE:BAUD",
}


def parse_endpoint(url: str) -> Endpoint:
    """The endpoint a connection string names. ValueError with a one-line reason
    that names the forms expected."""
    if not isinstance(url, str) or not url.strip():
        raise ValueError(f"expected a connection string: {EXPECTED_FORMS}")
    text = url.strip()
    if _is_path(text):
        return _serial_mavproxy(text)
    scheme, sep, rest = text.partition(":")
    if not sep:
        raise ValueError(f"expected {EXPECTED_FORMS}")
    scheme = scheme.lower()
    if rest.startswith("//"):
        rest = rest[2:]
    if scheme in _UDP_SCHEMES:
        listen = _UDP_SCHEMES[scheme]
        host, port = _host_port(rest, scheme, allow_empty_host=listen)
        return UdpEndpoint(listen, host or "0.0.0.0", port)
    if scheme in _TCP_SCHEMES:
        host, port = _host_port(rest, scheme, allow_empty_host=False)
        return TcpEndpoint(host, port)
    if scheme == "serial":
        return _serial_url(rest)
    if scheme in _UNSUPPORTED:
        raise ValueError(f"{scheme}: {_UNSUPPORTED[scheme]}")
    raise ValueError(f"unknown scheme {scheme!r}: expected {EXPECTED_FORMS}")


def pymavlink_device(endpoint: Endpoint) -> tuple[str, int]:
    """The (device, baud) pymavlink's `mavutil.mavlink_connection` takes for an
    endpoint (the field tools talk through pymavlink's own transports)."""
    if isinstance(endpoint, SerialEndpoint):
        return endpoint.device, endpoint.baud
    if isinstance(endpoint, TcpEndpoint):
        return f"tcp:{endpoint.host}:{endpoint.port}", DEFAULT_BAUD
    return f"{endpoint.scheme}:{endpoint.host}:{endpoint.port}", DEFAULT_BAUD


def endpoint_port(endpoint: Endpoint) -> int | None:
    """The network port of an endpoint (None for a serial device)."""
    return None if isinstance(endpoint, SerialEndpoint) else endpoint.port


def _is_path(text: str) -> bool:
    return text.startswith(("/", "./", "../"))


def _host_port(rest: str, scheme: str, *, allow_empty_host: bool) -> tuple[str, int]:
    form = f"{scheme}:HOST:PORT"
    host, sep, port_text = rest.rpartition(":")
    if not sep or "/" in rest:
        raise ValueError(f"expected {form}, got {scheme}:{rest}")
    if host.startswith("[") and host.endswith("]"):
        raise ValueError(f"IPv6 addresses are not supported: expected {form} with an IPv4 host or a name")
    if ":" in host:
        raise ValueError(f"expected {form}, got {scheme}:{rest}")
    if not host and not allow_empty_host:
        raise ValueError(f"expected a host in {form}")
    return host, parse_port(port_text)


def _baud(text: str) -> int:
    try:
        baud = int(text)
    except ValueError:
        raise ValueError(f"expected a baud rate, got {text!r}") from None
    if baud not in STANDARD_BAUDS:
        raise ValueError(f"baud rate {baud} is not a standard rate (expected one of "
                         f"{', '.join(map(str, STANDARD_BAUDS))})")
    return baud


def _serial_url(rest: str) -> SerialEndpoint:
    """`/dev/ttyAMA0:921600` or `/dev/ttyAMA0` (after `serial://` or `serial:`)."""
    if not _is_path(rest):
        raise ValueError(f"expected serial:///dev/DEVICE:BAUD (an absolute device path), got serial:{rest}")
    path, sep, tail = rest.rpartition(":")
    if sep and tail.isdigit():
        return SerialEndpoint(_device(path), _baud(tail))
    return SerialEndpoint(_device(rest), DEFAULT_BAUD)


def _serial_mavproxy(text: str) -> SerialEndpoint:
    """`/dev/ttyACM0,115200` or `/dev/ttyACM0`."""
    path, sep, tail = text.rpartition(",")
    if sep:
        return SerialEndpoint(_device(path), _baud(tail.strip()))
    return SerialEndpoint(_device(text), DEFAULT_BAUD)


def _device(path: str) -> str:
    if not path or path.endswith("/"):
        raise ValueError(f"expected a serial device path such as /dev/ttyACM0, got {path!r}")
    return path
