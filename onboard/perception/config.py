"""The `perception:` section: where the boat's perception stream comes from
(the simulator, or a camera service on the boat) and how old a neighbour record
may be. Read by onboard/config_reader.py."""
from __future__ import annotations

from dataclasses import dataclass

from onboard.config_reader import FieldError, setting
from onboard.endpoints import split_host_port

# The perception stream (camera frames, neighbour records) is served one port above
# the autopilot's (onboard/perception/wire.py).
PERCEPTION_PORT_OFFSET = 1


def parse_tcp_url(url: str) -> tuple[str, int]:
    """'tcp:127.0.0.1:14551' -> ('127.0.0.1', 14551). Raises ValueError with the reason."""
    _, host, port = split_host_port(url, ("tcp",), "tcp:HOST:PORT")
    return host, port


def default_perception_url(autopilot_port: int) -> str:
    """tcp:127.0.0.1:<autopilot port + 1>: where the simulator serves boat i's stream
    (14551 + 10*(i-1) with the default autopilot ports)."""
    return f"tcp:127.0.0.1:{autopilot_port + PERCEPTION_PORT_OFFSET}"


@dataclass(frozen=True, slots=True)
class PerceptionConfig:
    url: str = setting()                           # tcp:HOST:PORT; default: the autopilot's port + 1
    max_age_s: float = setting(0.5, gt=0, le=10)   # neighbour records older than this are not used
    startup_wait_s: float = setting(5.0, ge=0, le=120)   # wall seconds to wait for the stream at start

    def __post_init__(self):
        try:
            parse_tcp_url(self.url)
        except ValueError as exc:
            raise FieldError("url", f"{exc}, got {self.url!r}") from None


def seen_through(boat_cfg) -> str:
    """Where a mission's frames come from, for its status line: the boat's own
    cameras (`cameras:`), or the perception stream."""
    if boat_cfg.cameras:
        return "cameras " + ", ".join(c.name for c in boat_cfg.cameras)
    return f"perception {boat_cfg.perception.url}"
