"""The lockstep floor of `scarab bench swarm`: real processes (a simulator of
emulated autopilots, one talking boat per boat) stepping in lockstep over UDP."""
from hil_sim.lockstep_floor import measure_floor


def test_the_floor_steps_every_boat_in_lockstep():
    floor = measure_floor(boats=3, duration_s=3.0, port_base=14550)
    assert floor["boats"] == 3 and floor["sim_time_s"] == 3.0
    assert floor["lockstep_timeouts"] == 0            # every boat answered every boundary
    assert floor["rtf"] > 1.0                         # talking alone runs faster than real time
