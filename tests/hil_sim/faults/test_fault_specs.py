"""Faults as the scenario file and the command line give them, and what a faulty
thruster does with its command."""
import math

import pytest
import yaml

from hil_sim.faults import (Fault, FaultError, FaultSchedule, check_boats, disabled_bays,
                            fault_from_mapping, fault_from_text, fault_text, faults_from_list,
                            thruster_commands_with_faults)
from hil_sim.scenario import ScenarioError, load_scenario, resolve_scenario_path


@pytest.mark.parametrize("text", ["link_drop:3:20:28", "gps_loss:1:10:end", "gps_loss:2:5:",
                                  "thruster:2:30::pod=2,mode=stuck,value=0.4",
                                  "thruster:1:0:60:mode=weak,value=0.25",
                                  "fog:2:20:60:visibility_m=10.0", "camera_blackout:1:3:9",
                                  "link_delay:1:20:60:delay_ms=300", "gust:1:20:40:speed_mps=8",
                                  "gust:2:5::speed_mps=6.5,direction_deg=270", "disable:3:40",
                                  "sensor_noise:1:5:9:sigma_dn=40", "low_light:2:5::light_level=0.03",
                                  "glare:1:5:9:intensity=5,sun_azimuth_deg=120",
                                  "glare:1:5:9:intensity=2.5,sun_azimuth_deg=0,sun_elevation_deg=30",
                                  "dirty_lens:3:0:20:coverage=0.5"])
def test_the_command_line_form_reads_back_to_the_same_fault(text):
    fault = fault_from_text(text)
    assert fault_from_text(fault_text(fault)) == fault


def test_a_fault_without_an_end_lasts_the_run():
    fault = fault_from_text("gps_loss:1:10:")
    assert math.isinf(fault.end_s) and fault.active(1e6) and not fault.active(9.99)
    assert fault.describe()["end_s"] is None


@pytest.mark.parametrize("text,names", [
    ("link_drop:3:20:10", "end_s: must be after start_s"),
    ("thruster:2:30::pod=0", "pod: expected a thruster number >= 1"),
    ("thruster:2:30::mode=stuck,value=3", "value: expected a number in [-1, 1]"),
    ("thruster:2:30::mode=weak,value=-0.5", "value: expected a number in [0, 1]"),
    ("bogus:1:2:3", "kind: expected one of link_drop"),
    ("fog:1:2:3", "visibility_m: missing"),
    ("fog:1:2:3:visibility_m=0", "visibility_m: expected a distance > 0"),
    ("thruster:1:0::colour=red", "colour: unknown key for a thruster fault"),
    ("gps_loss:x:1:2", "boat: expected a boat id"),
    ("gps_loss:1:-1:2", "start_s: expected a time >= 0"),
    ("link_delay:1:2:3", "delay_ms: missing"),
    ("link_delay:1:2:3:delay_ms=0", "delay_ms: expected a delay in (0, 60000] ms"),
    ("link_delay:1:2:3:delay_ms=1e6", "delay_ms: expected a delay in (0, 60000] ms"),
    ("gps_loss:1", "expected KIND:BOAT:START_S"),
    ("disable:3:40:50", "end_s: a disabled bay stays disabled"),
    ("gust:1:2:3", "speed_mps: missing"),
    ("gust:1:2:3:speed_mps=0", "speed_mps: expected a speed in (0, 40] m/s"),
    ("gust:1:2:3:speed_mps=100", "speed_mps: expected a speed in (0, 40] m/s"),
    ("gust:1:2:3:speed_mps=fast", "speed_mps: expected a number"),
    ("gust:1:2:3:speed_mps=8,direction_deg=360", "direction_deg: expected the direction it blows from"),
    ("gust:1:2:3:speed_mps=8,direction_deg=east", "direction_deg: expected a number"),
    ("gust:1:2:3:speed_mps=8,delay_ms=3", "delay_ms: unknown key for a gust fault"),
    ("sensor_noise:1:2:3", "sigma_dn: missing"),
    ("sensor_noise:1:2:3:sigma_dn=0", "sigma_dn: expected a noise sd in grey levels in (0, 255]"),
    ("sensor_noise:1:2:3:sigma_dn=loud", "sigma_dn: expected a number"),
    ("low_light:1:2:3:light_level=0", "light_level: expected a fraction of daylight in (0, 1]"),
    ("low_light:1:2:3:light_level=1.5", "light_level: expected a fraction of daylight in (0, 1]"),
    ("glare:1:2:3:sun_azimuth_deg=90", "intensity: missing"),
    ("glare:1:2:3:intensity=20,sun_azimuth_deg=90", "intensity: expected a veil at the sun"),
    ("glare:1:2:3:intensity=2", "sun_azimuth_deg: missing"),
    ("glare:1:2:3:intensity=2,sun_azimuth_deg=360", "sun_azimuth_deg: expected the sun's azimuth in deg in [0, 360)"),
    ("glare:1:2:3:intensity=2,sun_azimuth_deg=9,sun_elevation_deg=-5", "sun_elevation_deg: expected the sun's"),
    ("dirty_lens:1:2:3:coverage=1.2", "coverage: expected a fraction of the lens in (0, 1]"),
    ("dirty_lens:1:2:3:coverage=0.5,sigma_dn=3", "sigma_dn: unknown key for a dirty_lens fault"),
])
def test_a_bad_fault_is_refused_with_the_key_named(text, names):
    with pytest.raises(FaultError) as error:
        fault_from_text(text)
    assert names in str(error.value) and "\n" not in str(error.value)


def test_the_scenario_list_names_the_entry_and_checks_the_boat():
    with pytest.raises(FaultError, match=r"faults\[1\]\.start_s: missing"):
        faults_from_list([{"kind": "gps_loss", "boat": 1, "start_s": 0}, {"kind": "gps_loss", "boat": 1}], [1])
    with pytest.raises(FaultError, match="boat 9 is not in the scenario"):
        faults_from_list([{"kind": "gps_loss", "boat": 9, "start_s": 1}], [1, 2])


def test_a_scenario_with_a_bad_fault_is_refused_before_anything_starts(tmp_path):
    data = yaml.safe_load(resolve_scenario_path("link-loss").read_text())
    data["faults"] = [{"kind": "link_drop", "boat": 7, "start_s": 1}]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError, match="bad.yaml: faults: boat 7 is not in the scenario"):
        load_scenario(str(path))
    assert load_scenario("link-loss").faults == (Fault("link_drop", 3, 20.0, 28.0),)


def test_a_dead_stuck_or_weak_pod_changes_only_its_own_command():
    commands = [0.8, -0.6]
    assert thruster_commands_with_faults(commands, [Fault("thruster", 1, 0, pod=1, mode="dead")]) == [0.0, -0.6]
    assert thruster_commands_with_faults(commands, [Fault("thruster", 1, 0, pod=2, mode="stuck", value=0.3)]) \
        == [0.8, 0.3]
    assert thruster_commands_with_faults(commands, [Fault("thruster", 1, 0, pod=1, mode="weak", value=0.5)]) \
        == [0.4, -0.6]
    assert thruster_commands_with_faults(commands, [Fault("thruster", 1, 0, pod=5)]) == commands


def test_the_schedule_reports_each_start_and_end_once():
    events = []
    schedule = FaultSchedule([Fault("gps_loss", 2, 1.0, 2.0), Fault("link_drop", 1, 0.5, 0.7)],
                             on_event=lambda name, t, **fields: events.append((name, t, fields["kind"])))
    seen = [len(schedule.active(2, t / 10)) for t in range(30)]
    assert seen == [0] * 10 + [1] * 10 + [0] * 10
    assert events == [("fault_start", 1.0, "gps_loss"), ("fault_end", 2.0, "gps_loss")]
    assert schedule.boat_has(1, "link_drop") and not schedule.boat_has(2, "link_drop")


def test_a_link_delay_is_a_whole_number_of_control_periods():
    # the boat answers a boundary's telemetry: delayed between boundaries, a lockstep
    # step would depend on when its answer came
    check_boats([fault_from_text("link_delay:1:2:3:delay_ms=300")], [1], "--fault", 0.1)
    with pytest.raises(FaultError, match=r"delay_ms: expected a whole number of control periods \(100 ms\), "
                                         "got 250"):
        check_boats([fault_from_text("link_delay:1:2:3:delay_ms=250")], [1], "--fault", 0.1)
    with pytest.raises(FaultError, match=r"faults: delay_ms: expected a whole number"):
        faults_from_list([{"kind": "link_delay", "boat": 1, "start_s": 2, "delay_ms": 50}], [1],
                         control_period_s=0.1)


def test_the_state_of_a_boat_says_what_its_link_and_cameras_do():
    schedule = FaultSchedule([Fault("link_delay", 1, 1.0, 5.0, delay_ms=300.0),
                              Fault("link_delay", 1, 2.0, 3.0, delay_ms=1200.0),
                              Fault("fog", 1, 0.0, visibility_m=10.0)])
    assert schedule.at(1, 1.5).link_delay_s == 0.3 and schedule.at(1, 2.5).link_delay_s == 1.2
    assert schedule.at(1, 6.0).link_delay_s == 0.0 and schedule.at(2, 2.5).link_delay_s == 0.0

    class Seen:
        def __init__(self, x, y):
            self.x_fwd_m, self.y_stbd_m = x, y

    near, far = Seen(3.0, 1.0), Seen(6.0, 0.0)
    state = schedule.at(1, 0.5)
    assert state.sees([near, far]) == [near] and state.sees(None) is None
    assert FaultSchedule([Fault("camera_blackout", 1, 0.0)]).at(1, 1.0).sees([near]) == []


class _Seen:
    def __init__(self, x, y, capture_ms=0, neighbour_id=2):
        self.x_fwd_m, self.y_stbd_m = x, y
        self.capture_ms, self.neighbour_id = capture_ms, neighbour_id


def test_the_camera_faults_give_the_worst_of_each_degradation_and_filter_what_is_seen():
    from hil_sim.camera.conditions import CLEAR
    state = FaultSchedule([fault_from_text("sensor_noise:1:0:10:sigma_dn=30"),
                           fault_from_text("sensor_noise:1:0:10:sigma_dn=40"),
                           fault_from_text("low_light:1:0:10:light_level=0.08"),
                           fault_from_text("glare:1:0:10:intensity=5,sun_azimuth_deg=90")]).at(1, 1.0)
    c = state.camera_conditions
    assert (c.noise_sigma_dn, c.light_level, c.glare_intensity, c.sun_azimuth_deg) == (40.0, 0.08, 5.0, 90.0)
    assert FaultSchedule([]).at(1, 1.0).camera_conditions is CLEAR
    # heading east (the sun's azimuth): what lies ahead is in the glare, what lies astern is not
    near_ahead, near_astern, far_astern = _Seen(3.0, 0.0), _Seen(-3.0, 0.0), _Seen(-20.0, 0.0)
    seen = state.sees([near_ahead, near_astern, far_astern], heading_rad=math.pi / 2)
    assert seen == [near_astern]              # sigma 40: found out to 17 m
    assert state.sees([near_ahead], heading_rad=-math.pi / 2) == [near_ahead]


def test_a_dirty_lens_hides_the_same_bearings_every_time():
    state = FaultSchedule([fault_from_text("dirty_lens:2:0::coverage=0.5")]).at(2, 1.0)
    ring = [_Seen(5.0 * math.cos(math.radians(a)), 5.0 * math.sin(math.radians(a))) for a in range(0, 360, 5)]
    seen = state.sees(ring)
    assert 0 < len(seen) < len(ring) and state.sees(ring, heading_rad=1.0) == seen


def test_heavy_noise_misses_a_share_of_frames_the_same_in_every_run():
    state = FaultSchedule([fault_from_text("sensor_noise:1:0::sigma_dn=60")]).at(1, 1.0)
    frames = [[_Seen(3.0, 0.0, capture_ms=100 * k, neighbour_id=n) for n in (2, 3)] for k in range(200)]
    found = [len(state.sees(frame)) for frame in frames]
    assert sum(found) / 400 == pytest.approx(0.42, abs=0.07)
    assert found == [len(state.sees(frame)) for frame in frames]


def test_a_disabled_bay_stays_disabled_from_its_start():
    fault = fault_from_text("disable:3:40")
    assert fault == Fault("disable", 3, 40.0) and fault_from_text("disable:3:40:end") == fault
    assert fault.active(1e6) and not fault.active(39.99)
    assert disabled_bays([fault, Fault("disable", 3, 20.0), Fault("link_drop", 2, 1.0, 2.0)]) == {3: 20.0}
    state = FaultSchedule([fault]).at(3, 41.0)
    assert state.disabled and state.link_dropped and not FaultSchedule([fault]).at(3, 39.0).disabled


def test_a_scenario_file_gives_the_camera_faults_with_their_keys_named():
    faults = faults_from_list([{"kind": "glare", "boat": 1, "start_s": 5, "end_s": 9, "intensity": 4,
                                "sun_azimuth_deg": 200},
                               {"kind": "dirty_lens", "boat": 2, "start_s": 0, "coverage": 0.3}], [1, 2])
    assert faults[0].sun_elevation_deg == 10.0 and faults[1].coverage == 0.3 and math.isinf(faults[1].end_s)
    with pytest.raises(FaultError, match=r"^faults\[0\]\.light_level: expected a fraction of daylight"):
        faults_from_list([{"kind": "low_light", "boat": 1, "start_s": 0, "light_level": 0}], [1])
    with pytest.raises(FaultError, match=r"^faults\[0\]\.sigma: unknown key for a sensor_noise fault"):
        faults_from_list([{"kind": "sensor_noise", "boat": 1, "start_s": 0, "sigma_dn": 9, "sigma": 9}], [1])
