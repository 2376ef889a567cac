"""How sure a formation boat is of what it sees, and what it does when it goes
blind.

A formation boat's own-state uncertainty is its sight: it steers on neighbour
positions alone, so what it knows ages with its newest sighting and thins with
the number of neighbours in it. `SightWatch` keeps `blind_s`, the time since the
boat last saw any neighbour, counted only once it has seen one within `near_m`:
a boat still looking for its neighbours (the start, a neighbour out of range)
is searching, which the formation controller does on its own; a boat that had a
neighbour a few metres off and then sees nobody at all has lost its cameras,
since neighbours that close cannot all leave its view at once. Past
`slow_after_s` the speed command falls linearly to zero at `hold_after_s`, from
where the boat holds its heading and does not drive (its neighbours, which
still see it, keep their places on it); the first sighting ends it. Pure.
"""
from __future__ import annotations

from dataclasses import dataclass

from onboard.config_reader import FieldError, setting


@dataclass(frozen=True, slots=True)
class BlindConfig:
    enabled: bool = setting(False)
    near_m: float = setting(8.0, gt=0)           # a sighting this close arms the watch
    slow_after_s: float = setting(1.0, gt=0)     # seeing nobody this long: slow down ...
    hold_after_s: float = setting(3.0, gt=0)     # ... to holding the heading, not driving

    def __post_init__(self):
        if not self.hold_after_s > self.slow_after_s:
            raise FieldError("hold_after_s", f"expected a number > slow_after_s ({self.slow_after_s:g}), "
                             f"got {self.hold_after_s:g}")


@dataclass
class SightWatch:
    cfg: BlindConfig
    last_sight_s: float | None = None    # the latest tick with a neighbour in view, once armed
    phase: str = "seeing"                # seeing | slowing | holding

    def update(self, now_s: float, ranges_m: list[float]) -> list[tuple[str, str, dict]]:
        """This tick's neighbour ranges; the events of a change of phase."""
        if not self.cfg.enabled:
            return []
        blind_s = self.blind_s(now_s)
        if ranges_m:
            if self.last_sight_s is not None or min(ranges_m) <= self.cfg.near_m:
                self.last_sight_s = now_s
            return self._to("seeing", blind_s, len(ranges_m))
        if blind_s is None or blind_s < self.cfg.slow_after_s:
            return []
        return self._to("holding" if blind_s >= self.cfg.hold_after_s else "slowing", blind_s, 0)

    def blind_s(self, now_s: float) -> float | None:
        return None if self.last_sight_s is None else now_s - self.last_sight_s

    def speed_factor(self, now_s: float) -> float:
        blind_s = self.blind_s(now_s)
        if not self.cfg.enabled or blind_s is None or self.phase == "seeing":
            return 1.0
        span = self.cfg.hold_after_s - self.cfg.slow_after_s
        return min(1.0, max(0.0, (self.cfg.hold_after_s - blind_s) / span))

    def _to(self, phase: str, blind_s: float | None, count: int) -> list[tuple[str, str, dict]]:
        if phase == self.phase:
            return []
        was, self.phase = self.phase, phase
        blind_s = round(blind_s or 0.0, 3)
        if phase == "seeing":
            return [("sight_regained", f"neighbours in view again ({count}) after {blind_s:.1f} s blind",
                     {"neighbours": count, "was": was})]
        if phase == "slowing":
            return [("sight_lost", f"no neighbour seen for {blind_s:.1f} s (one was within "
                     f"{self.cfg.near_m:g} m): slowing", {"blind_s": blind_s})]
        return [("sight_hold", f"blind for {blind_s:.1f} s: holding heading, not driving, until a "
                 "neighbour is seen", {"blind_s": blind_s})]
