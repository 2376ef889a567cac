"""The bus's key space (docs/rf.md, "Key space"). One fleet lives under
`scarab/<fleet>/`; a boat publishes under its own id, the shore under `shore`:

    scarab/<fleet>/<boat>/state     the boat's state and health, at rf.state_rate_hz
    scarab/<fleet>/<boat>/ack       its answer to each swarm command
    scarab/<fleet>/<boat>/notice    'unit disabled' notices it shares
    scarab/<fleet>/shore/command    swarm commands (hold, resume, change_shape, return)

Everyone subscribes to `scarab/<fleet>/**` once and sorts by key: another fleet's
traffic never arrives (Zenoh routes by key), and a key of our fleet that fits
none of these is counted as foreign and dropped."""
from __future__ import annotations

from dataclasses import dataclass

ROOT = "scarab"
SHORE = "shore"
BOAT_TOPICS = ("state", "ack", "notice")


def fleet_keys(fleet: str) -> str:
    """The one subscription of a fleet member."""
    return f"{ROOT}/{fleet}/**"


def boat_key(fleet: str, boat_id: int, topic: str) -> str:
    if topic not in BOAT_TOPICS:
        raise ValueError(f"unknown boat topic {topic!r}")
    return f"{ROOT}/{fleet}/{boat_id}/{topic}"


def command_key(fleet: str) -> str:
    return f"{ROOT}/{fleet}/{SHORE}/command"


@dataclass(frozen=True, slots=True)
class Key:
    """A parsed key of our fleet: who published it (a boat id or 'shore') and the topic."""
    sender: int | str
    topic: str


def parse_key(fleet: str, key: str) -> Key | None:
    """A key expression -> Key, or None when it is not one of the fleet's keys above."""
    parts = str(key).split("/")
    if len(parts) != 4 or parts[0] != ROOT or parts[1] != fleet:
        return None
    sender, topic = parts[2], parts[3]
    if sender == SHORE:
        return Key(SHORE, topic) if topic == "command" else None
    if not sender.isdigit() or not 1 <= int(sender) <= 255 or sender != str(int(sender)):
        return None
    return Key(int(sender), topic) if topic in BOAT_TOPICS else None
