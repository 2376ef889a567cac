"""What a boat's faults do to its simulated link, GPS and serial port.

hil_sim/faults.py says which faults hold at an instant (a `FaultState`); this
applies one to a `SimBoat` at each physics substep. The thruster, gust and camera
faults act where their commands, forces and frames pass (the runner's substep,
the sensing and the camera rig), not here.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from hil_sim.autopilot.link_delay import stepped_link_delay
from hil_sim.faults import FaultState

if TYPE_CHECKING:
    from hil_sim.run_log import RunLog
    from hil_sim.runner import SimBoat
    from hil_sim.scenario import Scenario


def apply_faults(boat: "SimBoat", now: FaultState, now_s: float, scenario: "Scenario",
                 log: "RunLog | None") -> None:
    """The boat's faults at now_s (`now`) applied to its link, its autopilot's GPS
    and serial port; the boat keeps `now` for the thruster and camera faults."""
    was = boat.faults
    if was.link_dropped and not now.link_dropped and not boat.attached:
        # the link is back and its process is alive: wait for it again, so
        # the steps after the drop do not depend on how fast it reconnects
        boat.attached, boat.missed_steps = True, 0
        if log:
            log.event("boat_attached", now_s, boat=boat.boat_id, reason="its link is back")
    boat.autopilot.set_link_down(now.link_dropped)
    step = round(now_s / scenario.physics_dt_s)
    boat.autopilot.set_link_delay(*stepped_link_delay(
        boat.autopilot.link_delay_s, now.link_delay_s, step, scenario.physics_dt_s,
        scenario.substeps_per_control_step, scenario.control_period_s))
    if was.gps_lost or now.gps_lost:
        boat.autopilot.set_gps_lost(now.gps_lost)
    port = boat.autopilot.serial
    if port is not None and port.present == now.serial_gone:
        device = port.device_name
        boat.autopilot.set_serial_present(not now.serial_gone)
        if log:
            log.event("serial_gone" if now.serial_gone else "serial_back", now_s, boat=boat.boat_id,
                      device=device if now.serial_gone else port.device_name)
    boat.faults = now
