"""Parameter table and protocol, .parm files, telemetry intervals, GPS-off telemetry."""
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from ap_helpers import Runner, make_core
from hil_sim.autopilot.params import ParamFileError, ParamTable, ParamType, default_params_path

REPO = Path(__file__).resolve().parents[3]


def test_packaged_default_is_the_firmware_params_file():
    assert default_params_path().read_bytes() == (REPO / "firmware_params" / "sitl-bay.parm").read_bytes()


def test_parm_file_formats_and_errors(tmp_path):
    f = tmp_path / "a.parm"
    f.write_text("# comment\nCRUISE_SPEED 1.25\nWP_SPEED,1.75  # trailing comment\n"
                 "MAV_GCS_SYSID 7\n\n")
    p = ParamTable()
    p.load_file(f)
    assert p.get("CRUISE_SPEED") == 1.25 and p.get("WP_SPEED") == 1.75
    assert p.get("SYSID_MYGCS") == 7          # newer name mapped onto the 4.5 one
    bad = tmp_path / "b.parm"
    # a name the autopilot does not have is refused, and nothing of the file is applied
    bad.write_text("CRUISE_SPEED 1.0\nGUID_TIMEOUT 3\n")
    p = ParamTable()
    with pytest.raises(ParamFileError, match=r"b.parm:2: GUID_TIMEOUT is not a parameter of this autopilot"):
        p.load_file(bad)
    assert p.get("CRUISE_SPEED") == 2.0
    bad.write_text("CRUISE_SPEED 1\nCRUISE_SPEED 2\n")
    with pytest.raises(ParamFileError, match=r"b.parm:2: CRUISE_SPEED is already set on line 1"):
        ParamTable().load_file(bad)
    bad.write_text("CRUISE_SPEED 1\nWP_SPEED fast\n")
    with pytest.raises(ParamFileError, match=r"b.parm:2: value of WP_SPEED must be a number"):
        ParamTable().load_file(bad)
    bad.write_text("JUSTANAME\n")
    with pytest.raises(ParamFileError, match=r"b.parm:1: expected 'NAME VALUE'"):
        ParamTable().load_file(bad)
    with pytest.raises(ParamFileError, match="cannot read"):
        ParamTable().load_file(tmp_path / "missing.parm")


def test_set_float_coercion_like_ap_param():
    p = ParamTable()
    assert p.set("FS_ACTION", 2.9999) == 3.0           # INT8: +0.01 then truncate
    assert p.set("FS_ACTION", 1.7) == 1.0
    assert p.set("FS_ACTION", 300) == 127.0            # clamped to int8
    assert p.set("SERVO1_MIN", -1.5) == -1.0
    assert p.set("SERVO1_MIN", 40000) == 32767.0       # int16
    assert p.set("CRUISE_SPEED", 0.1) == pytest.approx(0.1, abs=1e-7)
    assert p.get("CRUISE_SPEED") != 0.1                # stored as float32
    assert p.type_of("FS_ACTION") == ParamType.INT8
    assert p.type_of("ARMING_CHECK") == ParamType.INT32
    assert p.type_of("CRUISE_SPEED") == ParamType.REAL32


def test_param_protocol_read_set_list():
    r = Runner(make_core())
    r.run(0.02)
    n = len(r.core.params)
    out = r.send(mav.MAVLink_param_request_read_message(1, 1, b"FS_ACTION", -1))
    pv = [m for m in out if m.get_type() == "PARAM_VALUE"]
    assert len(pv) == 1 and pv[0].param_id == "FS_ACTION"
    assert pv[0].param_type == mav.MAV_PARAM_TYPE_INT8
    assert pv[0].param_count == n and pv[0].param_index == r.core.params.index_of("FS_ACTION")
    # by index
    out = r.send(mav.MAVLink_param_request_read_message(1, 1, b"", 0))
    assert [m.param_index for m in out if m.get_type() == "PARAM_VALUE"] == [0]
    # set: echoed with the coerced value
    out = r.send(mav.MAVLink_param_set_message(1, 1, b"FS_ACTION", 1.6, mav.MAV_PARAM_TYPE_INT8))
    pv = [m for m in out if m.get_type() == "PARAM_VALUE"]
    assert pv and pv[0].param_value == 1.0 and r.core.params.get("FS_ACTION") == 1.0
    assert pv[0].param_index == 65535         # -1, as AP_Param::set_and_notify sends it
    # unknown names get no reply
    assert not r.send(mav.MAVLink_param_set_message(1, 1, b"NO_SUCH_PARAM", 1.0, 9))
    assert not r.send(mav.MAVLink_param_request_read_message(1, 1, b"NO_SUCH_PARAM", -1))
    # list: every parameter exactly once, over successive telemetry calls
    r.sent.clear()
    r.send(mav.MAVLink_param_request_list_message(1, 1))
    r.run(0.4)
    got = sorted(m.param_index for m in r.of_type("PARAM_VALUE"))
    assert got == list(range(n))


def count_in(r: Runner, name: str, seconds: float) -> int:
    r.sent.clear()
    r.run(seconds)
    return len(r.of_type(name))


def test_default_stream_rates_from_sr0():
    r = Runner(make_core(SR0_EXTRA1=10))
    assert count_in(r, "HEARTBEAT", 2.0) == 2
    assert count_in(r, "ATTITUDE", 2.0) == 20


def test_set_message_interval():
    r = Runner(make_core())
    r.run(0.1)
    assert r.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 200000) == mav.MAV_RESULT_ACCEPTED
    # one at once on the request, then on the multiples of 0.2 s
    assert count_in(r, "ATTITUDE", 2.0) == 11
    assert r.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 30, -1) == mav.MAV_RESULT_ACCEPTED
    assert count_in(r, "ATTITUDE", 1.0) == 0
    assert r.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 0) == mav.MAV_RESULT_ACCEPTED
    expected = int(r.core.params.get("SR0_EXTRA1"))
    assert count_in(r, "ATTITUDE", 1.0) == expected          # back to the SR0 default
    # a message outside any stream (SCALED_IMU) can be switched on
    assert r.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 26, 100000) == mav.MAV_RESULT_ACCEPTED
    assert count_in(r, "SCALED_IMU", 1.0) == 10
    # unknown id
    assert r.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 100000) == mav.MAV_RESULT_FAILED
    # GET_MESSAGE_INTERVAL replies with MESSAGE_INTERVAL
    r.sent.clear()
    assert r.command(mav.MAV_CMD_GET_MESSAGE_INTERVAL, 26) == mav.MAV_RESULT_ACCEPTED
    mi = r.of_type("MESSAGE_INTERVAL")
    assert mi and mi[0].message_id == 26 and mi[0].interval_us == 100000


def test_request_data_stream():
    r = Runner(make_core())
    r.run(0.1)
    r.send(mav.MAVLink_request_data_stream_message(1, 1, 6, 4, 1))   # POSITION at 4 Hz
    # one at once, then on the multiples of 0.25 s
    assert count_in(r, "GLOBAL_POSITION_INT", 2.0) == 9
    assert count_in(r, "LOCAL_POSITION_NED", 2.0) == 8
    r.send(mav.MAVLink_request_data_stream_message(1, 1, 0, 0, 0))   # ALL, stop
    r.sent.clear()
    r.run(2.0)
    assert {m.get_type() for m in r.sent} <= {"HEARTBEAT"}


def test_request_message_and_autopilot_version():
    r = Runner(make_core())
    r.run(0.1)
    r.sent.clear()
    assert r.command(mav.MAV_CMD_REQUEST_MESSAGE, 148) == mav.MAV_RESULT_ACCEPTED
    av = r.of_type("AUTOPILOT_VERSION")
    assert av and av[0].capabilities & mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert av[0].capabilities & mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    assert av[0].flight_sw_version >> 24 == 4
    assert r.command(mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1) == mav.MAV_RESULT_ACCEPTED
    assert len(r.of_type("AUTOPILOT_VERSION")) == 2
    assert r.command(mav.MAV_CMD_REQUEST_MESSAGE, 242) == mav.MAV_RESULT_ACCEPTED
    home = r.of_type("HOME_POSITION")[-1]
    assert home.latitude == round(47.3977e7) and home.longitude == round(8.5456e7)
    assert r.command(mav.MAV_CMD_REQUEST_MESSAGE, 9999) == mav.MAV_RESULT_FAILED


def test_gps_disabled_telemetry():
    r = Runner(make_core(gps=False, SR0_POSITION=5, SR0_EXT_STAT=5))
    r.run(1.0)
    gps = r.of_type("GPS_RAW_INT")
    assert gps and all(m.fix_type == mav.GPS_FIX_TYPE_NO_GPS for m in gps)
    gpi = r.of_type("GLOBAL_POSITION_INT")
    assert gpi and all(m.lat == 0 and m.lon == 0 for m in gpi)
    assert not r.of_type("LOCAL_POSITION_NED")
    assert not r.of_type("HOME_POSITION")
    assert r.command(mav.MAV_CMD_GET_HOME_POSITION) == mav.MAV_RESULT_FAILED
    st = r.of_type("SYS_STATUS")[-1]
    assert not st.onboard_control_sensors_health & mav.MAV_SYS_STATUS_SENSOR_GPS


def test_position_matches_truth_and_time_boot_ms():
    from ap_helpers import still_truth
    r = Runner(make_core(SIM_GPS_NOISE=0.0, SR0_POSITION=10),
               truth=lambda t: still_truth(t, north=10.0, east=-5.0, heading=1.0))
    r.run(1.0)
    lp = r.of_type("LOCAL_POSITION_NED")[-1]
    assert (lp.x, lp.y) == pytest.approx((10.0, -5.0), abs=1e-6)
    gp = r.of_type("GLOBAL_POSITION_INT")[-1]
    assert gp.time_boot_ms == lp.time_boot_ms and gp.time_boot_ms % 100 == 0
    assert gp.lat > round(47.3977e7) and gp.lon < round(8.5456e7)
    assert gp.hdg == pytest.approx(5730, abs=1)
    att = r.of_type("ATTITUDE")[-1]
    assert att.yaw == pytest.approx(1.0, abs=1e-6)


def test_noise_is_seeded():
    def trace(seed):
        r = Runner(make_core(seed=seed, SIM_GYR1_RND=1.0, SIM_GPS_NOISE=0.5))
        r.run(1.0)
        return [(m.xgyro, m.zgyro) for m in r.of_type("RAW_IMU")] + \
               [(m.lat, m.lon) for m in r.of_type("GPS_RAW_INT")]
    assert trace(3) == trace(3)
    assert trace(3) != trace(4)


@pytest.mark.parametrize("nav", ["gps-free", "extnav", "gps"])
def test_rendered_field_file_loads_and_is_a_skid_steer_boat(tmp_path, nav):
    from onboard.field.params_command import render_to_text
    boat = tmp_path / "boat3.parm"
    boat.write_text(render_to_text(boat_id=3, nav=nav, firmware="rover-4.5"))
    p = ParamTable()
    p.load_file(boat)
    assert p.get("FRAME_CLASS") == 2
    assert (p.get("SERVO1_FUNCTION"), p.get("SERVO3_FUNCTION")) == (73, 74)
    assert p.get("SYSID_THISMAV") == p.get("SYSID_MYGCS") == 3
    assert p.get("FS_GCS_ENABLE") == 1
    assert p.get("GPS_TYPE") == (1 if nav == "gps" else 0)
    assert p.get("EK3_SRC1_POSXY") == {"gps-free": 0, "extnav": 6, "gps": 3}[nav]


def test_field_parm_readme_explains_every_value():
    readme = (REPO / "firmware_params" / "README.md").read_text()
    for f in ("bay-field.template.parm", "bay-field.extnav.parm", "bay-field.gps.parm", "sitl-bay.parm"):
        for line in (REPO / "firmware_params" / f).read_text().splitlines():
            line = line.split("#", 1)[0].strip()
            if line:
                assert f"`{line.split()[0]}`" in readme, f"{f}: {line.split()[0]} not in README"


def test_bad_inputs_give_clear_errors(tmp_path, capsys):
    import socket

    from hil_sim.autopilot import AutopilotEmulator
    from hil_sim.autopilot.standalone import main as standalone_main
    bad = tmp_path / "bad.parm"
    bad.write_text("FRAME_CLASS two\n")
    assert standalone_main(["--port", "15549", "--params", str(bad)]) == 2
    assert "bad.parm:1: value of FRAME_CLASS must be a number" in capsys.readouterr().err
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    try:
        with pytest.raises(OSError, match=f"boat 3 autopilot: cannot bind udp 127.0.0.1:{port}"):
            AutopilotEmulator(boat_id=3, listen_port=port)
    finally:
        s.close()
    with pytest.raises(ValueError, match="boat_id must be an integer 1..255"):
        AutopilotEmulator(boat_id=0, listen_port=port)


def test_streams_fall_on_multiples_of_their_interval():
    """Whenever a stream is requested, after its first message it lands on the
    multiples of its interval, so each 0.1 s lockstep boundary carries it."""
    r = Runner(make_core())
    r.run(0.34)
    assert r.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 100000) == mav.MAV_RESULT_ACCEPTED
    start = len(r.sent)
    r.run(1.0)
    stamps = [m.time_boot_ms for m in r.sent[start:] if m.get_type() == "ATTITUDE"]
    assert len(stamps) >= 10
    assert all(ms % 100 == 0 for ms in stamps[1:]), stamps
