"""`scarab params render`: one boat's file from the fleet template (pure part)."""
import pytest

from onboard.field.params_command import render_to_text
from onboard.field.parm_file import parse_parm_text
from onboard.field.render import RenderError, RenderRequest, name_in_4_7, render_parm

TEMPLATE = ("# how to render: not copied\n\n# --- identity\nSYSID_THISMAV   {boat_id}\n"
            "SYSID_MYGCS,{boat_id}\nGPS_TYPE        0   # no GPS\nSR2_EXTRA1 10\nARMING_CHECK 1\n")


def values(text):
    return {p.name: p.value for p in parse_parm_text(text, "out")}


def test_boat_id_filled_in_and_layout_kept():
    out = render_parm(RenderRequest(7, "t.parm"), TEMPLATE)
    assert "how to render" not in out and out.startswith("# SCARAB boat 7: rendered")
    assert "SYSID_THISMAV   7\n" in out and "SYSID_MYGCS,7\n" in out
    assert "GPS_TYPE        0   # no GPS\n" in out and "# --- identity\n" in out


def test_overlay_replaces_in_place_and_appends_the_rest():
    out = render_parm(RenderRequest(2, "t.parm", "extnav"), TEMPLATE,
                      "GPS_TYPE 1\nVISO_TYPE 1\n", "o.parm")
    v = values(out)
    assert v["GPS_TYPE"] == 1 and v["VISO_TYPE"] == 1
    assert out.index("GPS_TYPE") < out.index("SR2_EXTRA1") < out.index("# --- from o.parm") < out.index("VISO_TYPE")
    assert "navigation extnav (o.parm)" in out


def test_4_7_names():
    v = values(render_parm(RenderRequest(9, "t.parm", firmware="rover-4.7"), TEMPLATE))
    assert v == {"MAV_SYSID": 9, "MAV_GCS_SYSID": 9, "GPS1_TYPE": 0, "MAV3_EXTRA1": 10, "ARMING_SKIPCHK": 0}
    assert name_in_4_7("SR0_RAW_SENS", 10) == ("MAV1_RAW_SENS", 10)
    assert name_in_4_7("CRUISE_SPEED", 1.5) == ("CRUISE_SPEED", 1.5)
    # every check but VisualOdometry (bit 18) to run -> that one to skip
    assert name_in_4_7("ARMING_CHECK", 785918) == ("ARMING_SKIPCHK", float(1 << 18))
    with pytest.raises(RenderError, match="ARMING_CHECK with bit 0"):
        name_in_4_7("ARMING_CHECK", 5)


@pytest.mark.parametrize("boat_id", [0, 256, -3])
def test_boat_id_range(boat_id):
    with pytest.raises(RenderError, match=r"--boat-id must be 1..255 \(it is the MAVLink system id\)"):
        render_parm(RenderRequest(boat_id, "t.parm"), TEMPLATE)


def test_template_errors_are_one_line():
    with pytest.raises(RenderError, match=r"t.parm: unknown placeholder \{site\}"):
        render_parm(RenderRequest(1, "t.parm"), "COMPASS_DEC {site}\n")
    with pytest.raises(RenderError, match=r"o.parm:1: value of GPS_TYPE must be a number"):
        render_parm(RenderRequest(1, "t.parm"), TEMPLATE, "GPS_TYPE none\n", "o.parm")
    with pytest.raises(RenderError, match="firmware 'rover-4.4'"):
        render_parm(RenderRequest(1, "t.parm", firmware="rover-4.4"), TEMPLATE)


def test_fleet_files_render_for_every_target():
    assert values(render_to_text(5))["SYSID_THISMAV"] == 5
    assert values(render_to_text(5, "gps"))["EK3_SRC1_POSXY"] == 3
    px4 = render_to_text(5, firmware="px4")
    assert "param set-default MAV_SYS_ID 5\n" in px4 and "{boat_id}" not in px4
