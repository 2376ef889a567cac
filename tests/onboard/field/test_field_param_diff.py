"""What `scarab params diff` reports (pure part), and the --connect forms."""
import pytest

from onboard.field.param_diff import describe, differences, sysid_mismatch
from onboard.field.param_link import LinkError, parse_connect
from onboard.field.param_values import INT8, INT16, REAL32, stored_value
from onboard.field.parm_file import as_float32, parse_parm_text


def test_values_compare_as_the_autopilot_stores_them():
    wanted = parse_parm_text("CRUISE_SPEED 0.3\nFS_ACTION 2.0\nSERVO1_MIN 1100.004\nWP_SPEED 2\n"
                             "GUID_TIMEOUT 3\n", "f.parm")
    remote = {"CRUISE_SPEED": (as_float32(0.3), REAL32), "FS_ACTION": (2.0, INT8),
              "SERVO1_MIN": (1100.0, INT16), "WP_SPEED": (as_float32(1.5), REAL32), "EXTRA": (1.0, INT8)}
    diffs = differences(wanted, remote)
    assert [(d.name, d.unknown) for d in diffs] == [("WP_SPEED", False), ("GUID_TIMEOUT", True)]
    text = describe(diffs)
    assert text[0].split() == ["WP_SPEED", "file", "2", "autopilot", "1.5"]
    assert text[1].startswith("GUID_TIMEOUT") and text[1].endswith("autopilot: no such parameter")
    assert text[-1] == "2 differences (1 not on the autopilot)"
    assert describe([]) == ["no differences"]


def test_integer_rules_are_ap_params():
    assert stored_value(INT8, 2.9999) == 3.0 and stored_value(INT8, 1.7) == 1.0
    assert stored_value(INT8, 300) == 127.0 and stored_value(INT16, -1.5) == -1.0
    assert stored_value(REAL32, 0.1) == as_float32(0.1) != 0.1


def test_a_file_for_another_boat_is_noticed():
    wanted = parse_parm_text("SYSID_THISMAV 3\nSYSID_MYGCS 3\n", "boat3.parm")
    assert sysid_mismatch(wanted, 3) is None
    assert "SYSID_THISMAV 3 but this autopilot is system 4" in sysid_mismatch(wanted, 4)
    assert "MAV_SYSID 2" in sysid_mismatch(parse_parm_text("MAV_SYSID 2\n", "f"), 4)


@pytest.mark.parametrize("text, device, baud", [
    ("udpin:0.0.0.0:14550", "udpin:0.0.0.0:14550", 115200),
    ("udpout:192.168.3.3:14550", "udpout:192.168.3.3:14550", 115200),
    ("udpin://0.0.0.0:14550", "udpin:0.0.0.0:14550", 115200),
    ("tcp:127.0.0.1:5760", "tcp:127.0.0.1:5760", 115200),
    ("tcpout:127.0.0.1:5760", "tcp:127.0.0.1:5760", 115200),
    ("/dev/ttyACM0", "/dev/ttyACM0", 115200),
    ("/dev/serial/by-id/usb-CubePilot,921600", "/dev/serial/by-id/usb-CubePilot", 921600),
    ("serial:///dev/ttyAMA0:921600", "/dev/ttyAMA0", 921600),
])
def test_connect_takes_the_autopilot_url_forms(text, device, baud):
    assert parse_connect(text) == (device, baud)


@pytest.mark.parametrize("text", ["udpout:host", "127.0.0.1:14550", "flight.tlog", "udpin:0.0.0.0:70000"])
def test_bad_connect_strings_name_the_forms(text):
    with pytest.raises(LinkError, match=r"--connect") as err:
        parse_connect(text)
    assert "\n" not in str(err.value)
    if not text.endswith("70000"):
        assert "udpout:HOST:PORT" in str(err.value)         # the form it expected
