"""The Zenoh session: one subscription to the fleet's keys, publishing, and an
inbox the event loop drains. Zenoh calls back on its own threads; the callback
only appends the raw sample to the inbox (bounded: a flood is dropped and
counted, never queued without end), and everything else happens on the event
loop when the boat drains it. Zenoh is imported when a bus is opened, never
before: a boat with RF off does not load it."""
from __future__ import annotations

import json
import threading
import time
from typing import Any, Callable

from onboard.comms.config import RfConfig
from onboard.comms.keys import fleet_keys
from onboard.comms.schema import encode

INBOX_MAX = 4096


class BusUnavailable(RuntimeError):
    """The bus cannot be opened; str() says why in one line."""


def zenoh_config(rf: RfConfig) -> Any:
    """The session's zenoh.Config from `rf:` (mode, endpoints, scouting)."""
    import zenoh
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(rf.mode))
    if rf.listen:
        config.insert_json5("listen/endpoints", json.dumps(list(rf.listen)))
    if rf.connect:
        config.insert_json5("connect/endpoints", json.dumps(list(rf.connect)))
    config.insert_json5("scouting/multicast/enabled", json.dumps(rf.multicast_scouting))
    return config


class ZenohBus:
    def __init__(self, rf: RfConfig, sender: int | str, wall_clock: Callable[[], float] = time.time):
        self.rf = rf
        self.fleet = rf.fleet
        self.sender = sender
        self.wall = wall_clock
        self.session = None
        self._subscriber = None
        self._lock = threading.Lock()
        self._inbox: list[tuple[str, bytes, float]] = []
        self.received = 0
        self.overflowed = 0
        self.sent = 0
        self._seq = 0

    def open(self) -> None:
        try:
            import zenoh
        except ImportError:
            raise BusUnavailable("eclipse-zenoh is not installed (the [rf] extra: pip install "
                                 "'scarab[rf]')") from None
        try:
            self.session = zenoh.open(zenoh_config(self.rf))
            self._subscriber = self.session.declare_subscriber(fleet_keys(self.fleet), self._on_sample)
        except Exception as exc:   # zenoh.ZError: a bad endpoint, a port in use
            self.close()
            raise BusUnavailable(f"cannot open the Zenoh session: {exc}") from None

    def _on_sample(self, sample) -> None:
        # On a Zenoh thread: only the bytes, nothing that can fail on bad input.
        item = (str(sample.key_expr), sample.payload.to_bytes(), self.wall())
        with self._lock:
            self.received += 1
            if len(self._inbox) >= INBOX_MAX:
                self.overflowed += 1
                return
            self._inbox.append(item)

    def drain(self) -> list[tuple[str, bytes, float]]:
        """Everything received since the last drain: (key, payload, received wall s)."""
        with self._lock:
            items, self._inbox = self._inbox, []
        return items

    def publish(self, key: str, kind: str, body: dict[str, Any]) -> None:
        if self.session is None:
            return
        payload = encode(kind, self.fleet, self.sender, self._seq, self.wall(), body)
        self._seq += 1
        self.session.put(key, payload)
        self.sent += 1

    def put_raw(self, key: str, payload: bytes) -> None:
        """Bytes as they are (the fuzz test's malformed messages)."""
        if self.session is not None:
            self.session.put(key, payload)

    def close(self) -> None:
        session, self.session = self.session, None
        if session is not None:
            try:
                session.close()
            except Exception:
                pass
