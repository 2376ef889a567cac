"""Time one Vessel.step with the full environment (current field, gusty wind,
20 wave components). Run: .venv/bin/python tools/bench_vessel_step.py
Prints microseconds per step; docs/physics.md records the figure."""
from __future__ import annotations

import time

from hil_sim.physics import Environment, EnvironmentConfig, Vessel, load_boat_model

CONFIG = EnvironmentConfig(current_speed_mps=0.3, current_towards_deg=270.0, current_shear_1ps=0.002,
                           wind_speed_mps=5.0, wind_from_deg=90.0, gust_std_mps=1.0,
                           gust_time_constant_s=4.0, wave_hs_m=0.25, wave_tp_s=2.5,
                           wave_from_deg=120.0, wave_components=20)


def microseconds_per_step(name: str, steps: int = 20000, env_on: bool = True, repeats: int = 3) -> float:
    model = load_boat_model(name)
    best = float("inf")
    for _ in range(repeats):
        env = Environment(CONFIG, seed=1) if env_on else None
        vessel = Vessel(model)
        t0 = time.perf_counter()
        for k in range(steps):
            vessel.step(0.02, (0.7, 0.6), env, k * 0.02)
        best = min(best, (time.perf_counter() - t0) / steps * 1e6)
    return best


if __name__ == "__main__":
    for boat in ("bay", "otter"):
        print(f"{boat}: {microseconds_per_step(boat):.1f} us/step with environment, "
              f"{microseconds_per_step(boat, env_on=False):.1f} us/step still water")
