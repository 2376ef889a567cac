"""The connection strings of the MAVLink ecosystem (onboard/link/endpoint.py), and
their check when a boat config is loaded."""
from __future__ import annotations

import pytest

from onboard.config import ConfigError, config_from_mapping
from onboard.link.endpoint import (DEFAULT_BAUD, SerialEndpoint, TcpEndpoint, UdpEndpoint,
                                   parse_endpoint)

ACCEPTED = [
    ("serial:///dev/ttyAMA0:921600", SerialEndpoint("/dev/ttyAMA0", 921600)),
    ("serial:/dev/ttyAMA0:921600", SerialEndpoint("/dev/ttyAMA0", 921600)),
    ("serial:///dev/ttyACM0", SerialEndpoint("/dev/ttyACM0", DEFAULT_BAUD)),
    ("/dev/ttyACM0,115200", SerialEndpoint("/dev/ttyACM0", 115200)),
    ("/dev/serial/by-id/usb-ArduPilot_Pixhawk1_1E0035-if00",
     SerialEndpoint("/dev/serial/by-id/usb-ArduPilot_Pixhawk1_1E0035-if00", DEFAULT_BAUD)),
    ("/dev/serial/by-path/platform-xhci-hcd.0-usb-0:1.3:1.0,57600",
     SerialEndpoint("/dev/serial/by-path/platform-xhci-hcd.0-usb-0:1.3:1.0", 57600)),
    ("./ttyBOAT1,115200", SerialEndpoint("./ttyBOAT1", 115200)),
    ("tcp://10.0.0.2:5760", TcpEndpoint("10.0.0.2", 5760)),
    ("tcp:127.0.0.1:5760", TcpEndpoint("127.0.0.1", 5760)),
    ("tcpout:localhost:5762", TcpEndpoint("localhost", 5762)),
    ("tcpout://localhost:5762", TcpEndpoint("localhost", 5762)),
    ("udpin://0.0.0.0:14550", UdpEndpoint(True, "0.0.0.0", 14550)),
    ("udpin:127.0.0.1:14550", UdpEndpoint(True, "127.0.0.1", 14550)),
    ("udp://:14540", UdpEndpoint(True, "0.0.0.0", 14540)),
    ("udp:0.0.0.0:14550", UdpEndpoint(True, "0.0.0.0", 14550)),
    ("udpout://192.168.1.2:14550", UdpEndpoint(False, "192.168.1.2", 14550)),
    ("udpout:127.0.0.1:14550", UdpEndpoint(False, "127.0.0.1", 14550)),
]

REFUSED = [
    ("tcpin:0.0.0.0:5760", "use tcp:HOST:PORT"),
    ("udpbcast:255.255.255.255:14550", "broadcast is not supported"),
    ("serial-hwfc:///dev/ttyAMA0:921600", "flow control is not supported"),
    ("serial://dev/ttyAMA0:921600", "serial:///dev/DEVICE:BAUD"),
    ("/dev/ttyACM0,250000", "not a standard rate"),
    ("/dev/ttyACM0,fast", "expected a baud rate"),
    ("udpout::14550", "expected a host in udpout:HOST:PORT"),
    ("tcp://:5760", "expected a host in tcp:HOST:PORT"),
    ("udpout:127.0.0.1", "expected udpout:HOST:PORT"),
    ("udpout:127.0.0.1:99999", "1..65535"),
    ("udpin:[::1]:14550", "IPv6"),
    ("http://127.0.0.1:80", "unknown scheme 'http'"),
    ("COM3", "serial:///dev/DEVICE:BAUD"),
]


@pytest.mark.parametrize("url, endpoint", ACCEPTED)
def test_each_spelling_is_accepted(url, endpoint):
    assert parse_endpoint(url) == endpoint
    cfg = config_from_mapping({"boat_id": 2, "autopilot": {"url": url},
                               "mission": {"waypoints_ned_m": [[0, 0], [10, 0]]}})
    assert cfg.autopilot.endpoint == endpoint


@pytest.mark.parametrize("url, why", REFUSED)
def test_refusals_say_what_was_expected(url, why):
    with pytest.raises(ValueError) as info:
        parse_endpoint(url)
    assert why in str(info.value)
    with pytest.raises(ConfigError) as info:
        config_from_mapping({"boat_id": 2, "autopilot": {"url": url},
                             "mission": {"waypoints_ned_m": [[0, 0], [10, 0]]}})
    message = str(info.value)
    assert "autopilot.url" in message and why in message and "\n" not in message


def test_an_empty_string_names_the_forms():
    with pytest.raises(ValueError, match="udpout:HOST:PORT.*serial:///dev/DEVICE:BAUD"):
        parse_endpoint(" ")


def test_a_serial_autopilot_keeps_the_perception_stream_on_the_boats_default_port():
    cfg = config_from_mapping({"boat_id": 2, "autopilot": {"url": "/dev/ttyACM0,115200"},
                               "mission": {"type": "dock", "standoff_cube_m": [5, 0],
                                           "cube": {"north_m": 0, "east_m": 0}}})
    assert cfg.perception.url == "tcp:127.0.0.1:14561"


def test_external_nav_needs_a_mission_with_its_own_pose():
    with pytest.raises(ConfigError, match="autopilot.external_nav: mission.type waypoints has no position"):
        config_from_mapping({"boat_id": 1, "autopilot": {"external_nav": True},
                             "mission": {"waypoints_ned_m": [[0, 0], [10, 0]]}})
    cfg = config_from_mapping({"boat_id": 1, "autopilot": {"external_nav": True},
                               "mission": {"type": "dock", "standoff_cube_m": [5, 0],
                                           "cube": {"north_m": 0, "east_m": 0}}})
    assert cfg.autopilot.external_nav


def test_the_ekf_origin_is_optional_checked_and_only_for_external_nav():
    dock = {"type": "dock", "standoff_cube_m": [5, 0], "cube": {"north_m": 0, "east_m": 0}}
    cfg = config_from_mapping({"boat_id": 1, "autopilot": {"external_nav": True}, "mission": dock})
    assert cfg.autopilot.ekf_origin_deg is None
    cfg = config_from_mapping({"boat_id": 1, "mission": dock,
                               "autopilot": {"external_nav": True, "ekf_origin_deg": [32.7, -97.2]}})
    assert cfg.autopilot.ekf_origin_deg == (32.7, -97.2)
    for autopilot, why in (({"external_nav": True, "ekf_origin_deg": [95, 0]}, r"within \+-90"),
                           ({"ekf_origin_deg": [32.7, -97.2]}, "only with external_nav: true")):
        with pytest.raises(ConfigError, match=f"autopilot.ekf_origin_deg: .*{why}"):
            config_from_mapping({"boat_id": 1, "autopilot": autopilot, "mission": dock})
