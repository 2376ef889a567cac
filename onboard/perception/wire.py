"""The perception stream: how camera frames and neighbour observation records
reach a boat process from the simulator (and, on a boat, from a camera
service), over one TCP connection per boat.

Boat i's stream is served on 127.0.0.1:14551+10*(i-1) (its autopilot port + 1).
Every message is one packet:

    uint32 header_length | uint32 payload_length | header (UTF-8 JSON) | payload

all big-endian. The header is a JSON object with at least `type` and
`time_boot_ms` (capture time on the autopilot clock); the payload is raw bytes
(an image) or empty. Types:

- `observations`: neighbour records seen by the boat's sensing at one instant,
  header `records`: list of {tag_id, x_fwd_m, y_stbd_m, cov_m2: [xx, xy, yy]}
  in the boat's body frame (x forward, y starboard).
  Optional `hazards`: list of {obstacle_id, x_fwd_m, y_stbd_m, inside, ends},
  the nearest edge point of each obstacle in range and (optional) where it ends
  to port and to starboard (hazard.py).
- `frame`: one camera image: header `camera` (name), `width`, `height`,
  `encoding` ("gray8"), `intrinsics` {fx, fy, cx, cy, dist: [...]}, `mount`
  {x_m, y_m, z_m, yaw_rad, pitch_rad, roll_rad} on the body; payload = pixels.

Pure encoding/decoding here; the sockets live with their users.
"""
from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from typing import Any

PACKET_HEADER = struct.Struct(">II")
MAX_HEADER_BYTES = 1 << 20          # 1 MiB of JSON is far beyond any sane record set
MAX_PAYLOAD_BYTES = 64 << 20        # a 4K colour frame is ~25 MiB


class WireError(ValueError):
    """A packet that cannot be decoded; the stream is out of step and must be reset."""


@dataclass
class Packet:
    header: dict[str, Any]
    payload: bytes = b""

    @property
    def kind(self) -> str:
        return str(self.header.get("type", ""))

    @property
    def time_boot_ms(self) -> int:
        return int(self.header.get("time_boot_ms", 0))


def perception_port(autopilot_port: int) -> int:
    return autopilot_port + 1


def encode_packet(header: dict[str, Any] | bytes, payload: bytes = b"") -> bytes:
    """A packet from its header (a dict, or its JSON text already encoded) and payload."""
    header_bytes = header if isinstance(header, bytes) else json.dumps(header, separators=(",", ":")).encode("utf-8")
    if len(header_bytes) > MAX_HEADER_BYTES or len(payload) > MAX_PAYLOAD_BYTES:
        raise WireError("packet too large")
    return PACKET_HEADER.pack(len(header_bytes), len(payload)) + header_bytes + payload


@dataclass
class PacketDecoder:
    """Incremental decoder: feed bytes as they arrive, take whole packets out."""

    _buffer: bytearray = field(default_factory=bytearray)

    def feed(self, data: bytes) -> list[Packet]:
        self._buffer.extend(data)
        packets = []
        while len(self._buffer) >= PACKET_HEADER.size:
            header_length, payload_length = PACKET_HEADER.unpack_from(self._buffer)
            if header_length > MAX_HEADER_BYTES or payload_length > MAX_PAYLOAD_BYTES:
                self._buffer.clear()
                raise WireError(f"packet sizes out of range ({header_length}, {payload_length})")
            total = PACKET_HEADER.size + header_length + payload_length
            if len(self._buffer) < total:
                break
            start = PACKET_HEADER.size
            raw_header = bytes(self._buffer[start:start + header_length])
            payload = bytes(self._buffer[start + header_length:total])
            del self._buffer[:total]
            try:
                header = json.loads(raw_header.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise WireError(f"packet header is not JSON: {exc}") from None
            if not isinstance(header, dict):
                raise WireError("packet header is not a JSON object")
            packets.append(Packet(header, payload))
        return packets
