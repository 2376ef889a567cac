"""The `rf:` section: whether this boat may transmit at all, and how it joins the
bus when it may. Read by onboard/config_reader.py like every other section; no
Zenoh import here, so a boat with RF off never loads it."""
from __future__ import annotations

import re
from dataclasses import dataclass

from onboard.config_reader import FieldError, setting

BUS_MODES = ("peer", "router", "client")
# A fleet name is one key segment of `scarab/<fleet>/...`: no wildcards, no slashes.
FLEET_PATTERN = re.compile(r"^[A-Za-z0-9_-]{1,32}$")
# Zenoh locators: PROTOCOL/ADDRESS, e.g. tcp/127.0.0.1:7447, udp/[::1]:7447, tls/boat3.local:7447.
ENDPOINT_PATTERN = re.compile(r"^(tcp|udp|tls|quic|ws|unixsock-stream)/\S+$")


def check_fleet(name: str) -> str:
    """The fleet name, or ValueError saying what a fleet name may be."""
    if not isinstance(name, str) or not FLEET_PATTERN.match(name):
        raise ValueError(f"expected 1-32 letters, digits, '-' or '_' (one key segment), got {name!r}")
    return name


def check_endpoint(text: str) -> str:
    if not ENDPOINT_PATTERN.match(text):
        raise ValueError(f"expected a Zenoh endpoint like tcp/127.0.0.1:7447, got {text!r}")
    return text


@dataclass(frozen=True, slots=True)
class RfConfig:
    allowed: bool = setting(False)            # false: no bus, no socket but the autopilot and cameras
    # The crew's fleet: the key space's second segment. Required when allowed, so two
    # crews on one lake never share a default and hear each other's commands.
    fleet: str | None = setting(None)
    mode: str = setting("peer", choices=BUS_MODES)   # Zenoh session mode
    listen: tuple[str, ...] = setting(())     # endpoints to listen on (empty: Zenoh's default)
    connect: tuple[str, ...] = setting(())    # endpoints to connect to (peers, a router)
    multicast_scouting: bool = setting(True)  # find peers on the LAN by multicast
    state_rate_hz: float = setting(4.0, gt=0, le=50)   # state messages, on the boat clock
    peer_timeout_s: float = setting(3.0, gt=0)  # a peer unheard this long (wall) is dropped from the view

    def __post_init__(self):
        if self.fleet is not None:
            try:
                check_fleet(self.fleet)
            except ValueError as exc:
                raise FieldError("fleet", str(exc)) from None
        elif self.allowed:
            raise FieldError("fleet", "missing (required when rf.allowed is true: the crew's fleet name, "
                             "e.g. fleet: lake-crew)")
        for key in ("listen", "connect"):
            for i, endpoint in enumerate(getattr(self, key)):
                try:
                    check_endpoint(endpoint)
                except ValueError as exc:
                    raise FieldError(f"{key}[{i}]", str(exc)) from None
        if self.allowed and self.mode == "client" and not self.connect:
            raise FieldError("connect", "missing (a client session needs a router to connect to)")


def load_rf_file(path) -> RfConfig:
    """The `rf:` section of a YAML file (a boat's config, or the shore's
    `shore-rf.yaml`) for a shore program; ConfigError (one line) on any problem,
    and when the file does not allow RF."""
    from onboard.config_reader import ConfigError, Section, read_dataclass, read_yaml_file
    root = Section(str(path), "", read_yaml_file(path, what="an rf: section"))
    rf = read_dataclass(root.section("rf"), RfConfig)
    root.used.update(root.data)          # a boat's config: its other sections are not ours
    if not rf.allowed:
        raise ConfigError(f"{path}: rf.allowed: false (or missing): the bus is joined only where RF "
                          "is allowed")
    return rf
