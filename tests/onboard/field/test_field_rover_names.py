"""Every line of the field parameter files is a Rover parameter with a value Rover
defines; the emulator holds only Rover's names (and its own EMU_*, SITL's SIM_*)."""
from pathlib import Path

import pytest

from hil_sim.autopilot.params import KNOWN_PARAMS
from onboard.field.params_command import NAV_OVERLAYS, render_to_text
from onboard.field.parm_file import parse_parm_text, read_parm_file
from onboard.field.rover_params import ROVER_4_5, ROVER_4_7, load_rover_params, problem_with

FIRMWARE_PARAMS = Path(__file__).resolve().parents[3] / "firmware_params"
ROVER = load_rover_params(ROVER_4_5)
ROVER_47 = load_rover_params(ROVER_4_7)
# In the 4.7 list (one board's full set) a feature's parameters appear only once the
# parameter that enables it is set; the file must set it.
ENABLED_BY_47 = {"BATT_": "BATT_MONITOR", "VISO_": "VISO_TYPE"}


def test_pinned_lists_are_whole():
    assert len(ROVER) > 4000 and len(ROVER_47) > 900
    assert {"SYSID_THISMAV", "FS_GCS_ENABLE", "EK3_SRC1_POSXY", "RC7_OPTION"} <= set(ROVER)
    assert {"MAV_SYSID", "MAV_GCS_SYSID", "MAV3_EXTRA1", "GPS1_TYPE"} <= set(ROVER_47)
    assert "GUID_TIMEOUT" not in ROVER and "GUID_TIMEOUT" not in ROVER_47


def test_the_check_catches_names_and_values():
    assert problem_with(ROVER, "GUID_TIMEOUT", 3) == "GUID_TIMEOUT is not an ArduPilot Rover parameter"
    assert "none of Rover's documented values" in problem_with(ROVER, "FS_ACTION", 9)
    assert "outside Rover's range" in problem_with(ROVER, "SYSID_THISMAV", 300)
    assert "sets bit(s) [9]" in problem_with(ROVER, "ARMING_CHECK", 1 << 9)
    assert problem_with(ROVER, "RC7_OPTION", 31) is None


@pytest.mark.parametrize("nav", list(NAV_OVERLAYS))
@pytest.mark.parametrize("boat_id", [1, 2, 255])
def test_every_rendered_line_is_a_rover_4_5_parameter(nav, boat_id):
    lines = parse_parm_text(render_to_text(boat_id, nav, "rover-4.5"), "rendered")
    problems = [p for line in lines if (p := problem_with(ROVER, line.name, line.value))]
    assert not problems
    assert {(p.name, p.value) for p in lines} >= {("SYSID_THISMAV", boat_id), ("SYSID_MYGCS", boat_id)}


@pytest.mark.parametrize("overlay", [f for f in NAV_OVERLAYS.values() if f])
def test_every_overlay_line_is_a_rover_parameter(overlay):
    for line in read_parm_file(FIRMWARE_PARAMS / overlay):
        assert problem_with(ROVER, line.name, line.value) is None


@pytest.mark.parametrize("nav", list(NAV_OVERLAYS))
def test_every_rendered_4_7_name_is_in_the_4_7_set(nav):
    lines = parse_parm_text(render_to_text(4, nav, "rover-4.7"), "rendered")
    values = {p.name: p.value for p in lines}
    for name in values:
        if name in ROVER_47:
            continue
        enabler = next((e for prefix, e in ENABLED_BY_47.items() if name.startswith(prefix)), None)
        assert enabler in ROVER_47 and values.get(enabler, 0) != 0, f"{name} is not a Rover 4.7 parameter"
    assert values["MAV_SYSID"] == values["MAV_GCS_SYSID"] == 4


def test_sitl_file_is_rover_but_for_sitl_and_emulator_names():
    for line in read_parm_file(FIRMWARE_PARAMS / "sitl-bay.parm"):
        if line.name.startswith(("SIM_", "EMU_")):
            continue
        assert problem_with(ROVER, line.name, line.value) is None


def test_the_emulator_holds_only_rover_names():
    invented = [s.name for s in KNOWN_PARAMS
                if s.name not in ROVER and not s.name.startswith(("EMU_", "SIM_"))]
    assert not invented
