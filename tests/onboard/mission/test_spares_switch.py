"""The formation mission's spares (onboard/mission/formation_spares.py): a boat that
sees a bay stop declares it, switches to the plan's gain set for it, keeps off the
hull; with RF allowed its notice reaches another boat over a real Zenoh session
(loopback, explicit endpoints, no scouting), which switches without having seen it."""
from __future__ import annotations

import time
from types import SimpleNamespace

import pytest

from onboard.formation.disabled import DisabledConfig
from onboard.formation.gain_design import design_gains
from onboard.formation.params import ControlParams
from onboard.formation.shapes import load_shape
from onboard.mission.formation_spares import SpareSwitch
from onboard.perception.record import NeighbourRecord
from rf_harness import free_tcp_port, wait_until

CFG = DisabledConfig()
PARAMS = ControlParams()


@pytest.fixture(scope="module")
def design():
    return design_gains(load_shape("raft-2x3-spares"))


def _records(design, observer: int, moved: dict[int, complex] | None = None) -> dict:
    """Every other bay seen where the shape puts it (this boat heading north', the
    shape's x to the east), some moved; body frame."""
    z = design.shape.positions_m
    me = z[design.shape.index_of(observer)]
    out = {}
    for k, bay in enumerate(design.shape.ids):
        if bay == observer:
            continue
        c = z[k] - me + (moved or {}).get(bay, 0j)      # shape plane: x east, y north
        out[bay] = NeighbourRecord(bay, x_fwd_m=c.imag, y_stbd_m=c.real, cov_m2=None, capture_ms=0)
    return out


def _events():
    log = []
    return log, (lambda event, message=None, **fields: log.append((event, fields)))


def _tick(switch, design, observer, t, moved=None):
    return switch.update(t, _records(design, observer, moved), 0.0, 0.0)


def test_a_bay_that_stops_is_declared_and_the_spare_takes_its_place(design):
    log, emit = _events()
    switch = SpareSwitch(design, 2, CFG, PARAMS, emit, lambda: None)
    start_s = CFG.calm_after_s + 1.0
    for k in range(int(start_s * 10)):
        assert _tick(switch, design, 2, k / 10) is None           # everyone in place
    new = None
    for k in range(int(start_s * 10), int(start_s * 10) + 180):
        t = k / 10
        # bay 3 drifts off its place at 0.1 m/s; this boat and the rest hold theirs
        new = _tick(switch, design, 2, t, {3: complex(0.1 * (t - start_s), 0)}) or new
        if new is not None:
            break
    assert new is not None and switch.out == {3}
    assert new.shape.ids == (1, 2, 7, 4, 5, 6, 8)                 # spare 7 in place 3
    assert [e for e, _ in log] == ["bay_disabled", "spares_switched"]
    assert log[0][1]["bay"] == 3 and "not under its own power" in log[0][1]["reason"]
    # counted once it is place_agree_m off its place among the others (4 s at 0.1 m/s), then the time
    off_s = CFG.place_agree_m / 0.1
    assert start_s + off_s + CFG.declare_after_s - 0.5 < t < start_s + off_s + 1.0 + CFG.declare_after_s
    # the hull in view is an obstacle kept hull_clearance_m off
    edges = switch.hull_edges(_records(design, 2, {3: 2.0}), hazard_clearance_m=3.0)
    assert [e.obstacle_id for e in edges] == [-3]


def test_a_bay_seen_close_is_kept_off_as_a_hull_declared_or_not(design):
    """A bay that stops coasts on, and does not back off: once the raft has formed, any
    bay nearer than a hull is kept off is an obstacle; a declared one at any range;
    the rest (and everything while the raft gathers) are left to the law."""
    switch = SpareSwitch(design, 2, CFG, PARAMS, *_events()[1:], lambda: None)
    keep_m = CFG.hull_radius_m + CFG.hull_clearance_m
    seen = _records(design, 2)                                   # everyone at the spacing, 3 m
    close = {**seen, 3: NeighbourRecord(3, x_fwd_m=0.0, y_stbd_m=keep_m - 0.3, cov_m2=None, capture_ms=0)}
    assert switch.hull_edges(close, hazard_clearance_m=3.0) == ()     # the raft not formed yet: the law's own
    for k in range(int(CFG.calm_after_s * 10) + 5):                  # the raft formed around every bay
        switch.update(k / 10, seen, 0.0, 0.0)
    assert switch.hull_edges(seen, hazard_clearance_m=3.0) == ()
    edges = switch.hull_edges(close, hazard_clearance_m=3.0)
    assert [e.obstacle_id for e in edges] == [-3]
    # its edge put so that the obstacles' clearance keeps this boat keep_m off its centre
    assert edges[0].y_stbd_m == pytest.approx(keep_m - 0.3 + 3.0 - keep_m) and not edges[0].inside


def test_a_notice_over_the_bus_switches_a_boat_that_never_saw_it(design):
    pytest.importorskip("zenoh")
    from onboard.comms.boat_comms import BoatComms
    from onboard.comms.config import RfConfig

    ports = [free_tcp_port(), free_tcp_port()]
    fleet = f"t{ports[0]}"

    def comms_for(boat_id, mine, other):
        rf = RfConfig(allowed=True, fleet=fleet, listen=(f"tcp/127.0.0.1:{mine}",),
                      connect=(f"tcp/127.0.0.1:{other}",), multicast_scouting=False)
        log, emit = _events()
        host = SimpleNamespace(cfg=SimpleNamespace(rf=rf, boat_id=boat_id), emit=emit,
                               clock=SimpleNamespace(latest_ms=None))
        comms = BoatComms(host)
        assert comms.open() == "open"
        return comms, log

    (sender, _), (hearer, heard) = comms_for(2, ports[0], ports[1]), comms_for(8, ports[1], ports[0])
    try:
        log, emit = _events()
        seeing = SpareSwitch(design, 2, CFG, PARAMS, emit, lambda: sender)
        log8, emit8 = _events()
        blind = SpareSwitch(design, 8, CFG, PARAMS, emit8, lambda: hearer)
        time.sleep(0.5)                                      # the two sessions meet
        t, declared_at = 0.0, None
        start_s = CFG.calm_after_s + 1.0                     # everyone in place until then
        while declared_at is None and t < 30:
            _tick(seeing, design, 2, t, {3: complex(0.1 * (t - start_s), 0)} if t > start_s else None)
            declared_at = t if seeing.out else None
            t += 0.1
        assert seeing.out == {3}
        # boat 8 never sees bay 3 move off (it sees everyone in place); the notice tells it
        started = time.monotonic()

        def switched():
            hearer.poll()
            return _tick(blind, design, 8, t) is not None or blind.out == {3}
        wait_until(switched, 10, "boat 8 switching on boat 2's notice")
        assert blind.out == {3} and blind.current.shape.ids == (1, 2, 7, 4, 5, 6, 8)
        assert time.monotonic() - started < 5
        assert [e for e, _ in log8] == ["spares_switched"]            # told, not declared
        assert any(e == "unit_notice" and f["unit"] == 3 and f["reported_by"] == 2 for e, f in heard)
    finally:
        sender.close()
        hearer.close()


def test_the_candidate_designs_are_worked_out_again_only_when_the_bays_out_or_the_suspects_change(design):
    _, emit = _events()
    switch = SpareSwitch(design, 2, CFG, PARAMS, emit, lambda: None)
    start_s = CFG.calm_after_s + 1.0
    keys, reused = [], 0
    for k in range(int(start_s * 10) + 180):
        t = k / 10
        moved = {3: complex(0.1 * (t - start_s), 0)} if t >= start_s else None
        before = switch._candidates
        _tick(switch, design, 2, t, moved)
        cached = switch._candidate_rows()
        key = switch._candidates_key
        if keys and key == keys[-1]:
            assert cached is before or before == []          # the same list, not built again
            reused += 1
        keys.append(key)
        switch._candidates_key = None                          # what a fresh computation gives
        assert switch._candidate_rows() == cached
    changes = [key for prev, key in zip(keys, keys[1:]) if key != prev]
    assert any(suspects for _, suspects in changes)             # bay 3 came under suspicion
    assert any(out for out, _ in changes)                       # and was declared
    assert reused > 0.9 * len(keys)
