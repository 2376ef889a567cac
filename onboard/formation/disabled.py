"""Telling, from what one boat sees, that another bay is out of service. Pure.

No message between boats is needed: each boat watches every bay of its formation
and declares one disabled on its own (docs/formation.md, "Spares").

**Under its own power.** At an instant, over the last `window_s`, a bay this boat
sees is under its own power when either

- it moves through the water at `power_speed_mps` or more: the length of its path
  through the water over the window, in steps of `step_s`, over the window's
  length. Its position through the water is where it is seen from here (body
  frame, turned into the compass frame by this boat's heading) plus where this
  boat is through the water (dead reckoned from the compass and the surge model's
  speed). Current and the common part of the wind's set move both boats alike and
  cancel, so a hull that only drifts with the water moves through it at about
  nothing; the path (not the net displacement) counts a boat that turns or backs
  and fills; the steps are long against the waves' rocking; or
- it has nothing to answer: the formation law, run as that bay would run it on
  what this boat sees of it and its neighbours in the design (the barycentric
  and distance terms, which are rotation equivariant, so this boat's frame does as
  well as its own: `asked_speeds_mps`), asks it for less than `answer_speed_mps`.
  A bay the law asks to move that does not move through the water is not
  answering the formation. The ask is judged only when the neighbours this boat
  sees carry `judged_coverage` of the bay's row (by weight): a neighbour missing
  from here may be the very one the bay follows. And it is the least over the
  designs the bay may be running (this boat's own, and those of the sets its own
  set of bays out and its two strongest suspects make), since the fleet learns
  of a bay out at different times (`least_asked_speeds_mps`).

A tick on which neither can be told (in view, not moving through the water, its
ask not known from here) neither counts nor breaks the time.

**Declared.** A bay once seen with nothing to answer for `calm_after_s` without a
break (so not while the formation is still gathering, when a live boat may wait out
of its place, and its ask dips below the threshold now and then) is declared disabled when it
has not been under its own power for `declare_after_s` without a break (seen and
not under its own power), or has not been seen for `unseen_after_s` although it is
one of this boat's neighbours in the design (a neighbour is meant to be in view,
but the live boats shuffle while a spare comes in, so that takes longer); another
bay may be hidden by a hull in between, and its time neither runs nor restarts
while it is out of sight. For `settle_s` after this boat's set of bays out
changed, nothing counts towards a declaration: while a spare comes in, the live
bays around the free place wait for it and are pushed off the disabled hull, so
the law asks them to move and they do not, which is not a fault. A declared bay
seen moving through the water at `recover_speed_mps` (more than `power_speed_mps`:
a drifting hull seen from a boat whose own dead reckoning errs must not come back)
for `recover_after_s` is in service again, and so is one declared for being out of sight once it has been seen
for `recover_after_s` (it is then judged on what is seen of it).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Iterable, Mapping, NamedTuple

from onboard.config_reader import FieldError, setting
from onboard.formation.law import formation_velocity
from onboard.formation.params import AgentGains, ControlParams


@dataclass(frozen=True, slots=True)
class DisabledConfig:
    """`mission.formation.spares:` (used only when the shape has spares)."""
    enabled: bool = setting(True)
    window_s: float = setting(4.0, gt=0)             # the speed through the water is over this
    step_s: float = setting(1.0, gt=0)               # ... along its path in steps this long
    power_speed_mps: float = setting(0.12, gt=0)     # this fast through the water is under power
    recover_speed_mps: float = setting(0.25, gt=0)   # a declared bay this fast is moving again
    answer_speed_mps: float = setting(0.15, gt=0)    # the law asking it for less: nothing to answer
    judged_coverage: float = setting(0.7, gt=0, le=1)   # the share of its row's weight seen to judge its ask
    calm_after_s: float = setting(5.0, ge=0)         # nothing to answer this long: watched from then on
    place_agree_m: float = setting(0.4, gt=0)        # the bays seen fit the shape this well: a view of places
    off_place_m: float = setting(1.0, gt=0)          # this far off its place in that view: not where it should be
    declare_after_s: float = setting(12.0, gt=0)     # not under power this long: disabled
    unseen_after_s: float = setting(60.0, gt=0)      # a neighbour not seen this long: disabled
    settle_s: float = setting(20.0, ge=0)            # after a change of the bays out, no new counting this long
    recover_after_s: float = setting(6.0, gt=0)      # a declared bay moving (or, declared unseen, seen) this long: back
    hull_radius_m: float = setting(0.6, gt=0)        # a disabled hull is an obstacle this size ...
    hull_clearance_m: float = setting(1.5, gt=0)     # ... kept this far off (hull to centre)

    def __post_init__(self):
        if not self.off_place_m > self.place_agree_m:
            raise FieldError("off_place_m", f"expected a number > place_agree_m "
                             f"({self.place_agree_m:g}), got {self.off_place_m:g}")
        if not self.recover_speed_mps >= self.power_speed_mps:
            raise FieldError("recover_speed_mps", f"expected a number >= power_speed_mps "
                             f"({self.power_speed_mps:g}), got {self.recover_speed_mps:g}")
        for name in ("declare_after_s", "unseen_after_s"):
            if not getattr(self, name) > self.window_s:
                raise FieldError(name, f"expected a number > window_s ({self.window_s:g}), "
                                 f"got {getattr(self, name):g}")


def under_own_power(speed_through_water_mps: float | None, asked_speed_mps: float | None,
                    cfg: DisabledConfig, off_place_m: float | None = None,
                    off_alone: bool = True) -> bool | None:
    """The module's definition, on one sample: None when it cannot be told this tick
    (not moving through the water, what the law asks of it not known, and not seen
    off its place among bays that fit the shape: `off_place_m`, and `off_alone`, no
    other off with it). A bay seen in its place among others that fit the shape
    (off_place_m below place_agree_m) answers the formation whatever the law asks of
    it from a part of its row."""
    if speed_through_water_mps is not None and speed_through_water_mps >= cfg.power_speed_mps:
        return True
    if off_place_m is not None and off_place_m < cfg.place_agree_m:
        return True
    if asked_speed_mps is None:
        return False if off_alone and off_place_m is not None and off_place_m >= cfg.off_place_m else None
    return asked_speed_mps < cfg.answer_speed_mps


class _Seen(NamedTuple):
    x_fwd_m: float
    y_stbd_m: float


def row_coverage(row: AgentGains, seen: Iterable[int]) -> float:
    """The share of a row's weight (sum of |gain|) on the neighbours in `seen`."""
    seen = set(seen)
    total = sum(abs(w) for w in row.gains.values())
    return sum(abs(w) for k, w in row.gains.items() if k in seen) / total if total > 0 else 0.0


def asked_speeds_mps(rows: Mapping[int, AgentGains], seen: Mapping[int, object], params: ControlParams,
                     scale: float = 1.0, coverage: float = 0.7) -> dict[int, float | None]:
    """The speed the formation law asks of each bay seen, from what this boat sees.

    rows: bay -> its row of the design; seen: bay -> its position from this boat
    (records with x_fwd_m, y_stbd_m, body frame), this boat at the origin. The law's
    barycentric and distance terms on the bay's neighbours as seen from here, taken
    relative to the bay (law.formation_velocity, which re-balances the row over the
    neighbours in view). None when fewer than two of them are seen or they carry less
    than `coverage` of the row's weight: the law re-balanced over part of a row is
    another law, and a neighbour missing from this boat's view may be the very one
    the bay is answering (a live bay following a drifting hull that this boat does
    not see is asked, from here, to go the other way)."""
    out: dict[int, float | None] = {}
    for j, row in rows.items():
        if j not in seen:
            continue
        xj, yj = seen[j].x_fwd_m, seen[j].y_stbd_m
        around = {k: _Seen(seen[k].x_fwd_m - xj, seen[k].y_stbd_m - yj) for k in row.gains if k in seen}
        if len(around) < 2 or row_coverage(row, around) < coverage:
            out[j] = None
            continue
        (vx, vy), _ = formation_velocity(row, around, params, scale)
        out[j] = math.hypot(vx, vy)
    return out


def least_asked_speeds_mps(row_sets: Iterable[Mapping[int, AgentGains]], seen: Mapping[int, object],
                           params: ControlParams, scale: float = 1.0,
                           coverage: float = 0.7) -> dict[int, float | None]:
    """asked_speeds_mps under each of several designs a bay may be running (one row
    set per design), the least for each bay; None where no design tells. A boat
    learns of a bay out at its own time, so while the fleet's views differ a live bay
    answers a design this boat no longer (or not yet) runs: it is judged on the one
    it answers best."""
    out: dict[int, float | None] = {}
    for rows in row_sets:
        for j, value in asked_speeds_mps(rows, seen, params, scale, coverage).items():
            if value is not None and (out.get(j) is None or value < out[j]):
                out[j] = value
            else:
                out.setdefault(j, None)
    return out


def _rigid_fit(places: Mapping[int, complex], seen: Mapping[int, complex],
               bays: list[int]) -> tuple[complex, complex, complex, dict[int, float]] | None:
    """The turn and shift that best lay the bays' places on where they are seen (least
    squares): (turn, places' centroid, seen centroid, residual per bay), or None."""
    cp = sum(places[k] for k in bays) / len(bays)
    cs = sum(seen[k] for k in bays) / len(bays)
    num = sum((places[k] - cp).conjugate() * (seen[k] - cs) for k in bays)
    if abs(num) == 0.0:
        return None
    rot = num / abs(num)
    return rot, cp, cs, {k: abs(seen[k] - cs - rot * (places[k] - cp)) for k in bays}


def off_place_m(places: Mapping[int, complex], seen: Mapping[int, complex],
                agree_m: float, trim: bool = True) -> dict[int, float]:
    """How far each bay seen is from its place in the shape as the others seen place it.

    places: bay -> its place in the shape plane (m); seen: bay -> where it is seen
    (shape-plane orientation of this boat's body frame, m; this boat among them at its
    own position). For each bay seen with at least three others: the shape is laid on
    the others by the rigid motion (turn and shift, least squares) that fits them best,
    and the bay's distance from its place in that fit is its entry, where the others
    fit within agree_m rms; where they do not, the one of them farthest off is left
    out too (a hull and the spare coming to its place are two bays off at once),
    if four remain and `trim`; else the others say nothing about it. A bay that stopped in its
    place while the others moved on, or that drifts while they hold theirs, is off
    its place though none of its own row is in view."""
    both = [j for j in seen if j in places]
    out: dict[int, float] = {}
    if len(both) < 4:
        return out
    for j in both:
        rest = [k for k in both if k != j]
        fit = _rigid_fit(places, seen, rest)
        if trim and fit is not None and math.sqrt(sum(r * r for r in fit[3].values()) / len(rest)) > agree_m:
            worst = max(rest, key=lambda k: fit[3][k])
            rest = [k for k in rest if k != worst]
            fit = _rigid_fit(places, seen, rest) if len(rest) >= 4 else None
        if fit is None or math.sqrt(sum(r * r for r in fit[3].values()) / len(rest)) > agree_m:
            continue
        rot, cp, cs, _ = fit
        out[j] = abs(seen[j] - cs - rot * (places[j] - cp))
    return out


@dataclass
class _Bay:
    track: deque = field(default_factory=deque)     # (t_s, position through the water, compass frame)
    armed: bool = False                             # seen with nothing to answer for calm_after_s
    calm_s: float = 0.0                             # how long, without a break, judged with nothing to answer
    unpowered_s: float = 0.0                        # how long, without a break, seen and not under power
    unseen_s: float = 0.0                           # how long, without a break, a neighbour not seen
    last_s: float | None = None                     # the last tick that counted
    moving_s: float = 0.0                           # a declared bay: how long it has moved (or been seen)
    unseen_declared: bool = False                   # declared for being out of sight


@dataclass
class DisabledWatch:
    """Which bays this boat holds disabled, from tick to tick."""
    cfg: DisabledConfig
    own_id: int
    disabled: set = field(default_factory=set)
    _bays: dict = field(default_factory=dict)
    _own_water: complex = 0j                         # this boat's dead reckoning through the water
    _own_s: float | None = None
    _settle_until_s: float = -math.inf

    def suspects(self) -> list[int]:
        """The bays in service now counted towards a declaration, the longest first."""
        counted = [(state.unpowered_s, bay) for bay, state in self._bays.items()
                   if bay not in self.disabled and state.unpowered_s > 0.0]
        return [bay for _, bay in sorted(counted, key=lambda item: (-item[0], item[1]))]

    def watched(self, bay: int) -> bool:
        """Whether this boat has seen the bay calm in its place (calm_after_s): the
        formation had formed around it."""
        state = self._bays.get(bay)
        return state is not None and state.armed

    def settle(self, now_s: float) -> None:
        """The set of bays out changed at now_s: nothing counts for settle_s."""
        self._settle_until_s = now_s + self.cfg.settle_s

    def speed_through_water_mps(self, bay: int) -> float | None:
        """Path length through the water over the window, in steps of step_s, per second."""
        track = self._bays[bay].track if bay in self._bays else ()
        if len(track) < 2 or track[-1][0] - track[0][0] < 0.7 * self.cfg.window_s:
            return None
        path, (t_last, p_last) = 0.0, track[0]
        for t, p in track:
            if t - t_last >= self.cfg.step_s - 1e-9:
                path += abs(p - p_last)
                t_last, p_last = t, p
        return path / (t_last - track[0][0]) if t_last > track[0][0] else None

    def update(self, now_s: float, seen_compass: Mapping[int, complex], heading_rad: float,
               speed_mps: float, asked: Mapping[int, float | None],
               watched: Iterable[int], neighbours: Iterable[int],
               asked_any: Mapping[int, float | None] | None = None,
               off_place: Mapping[int, float] | None = None,
               off_alone: Mapping[int, float] | None = None) -> list[tuple[str, int, str]]:
        """One tick. seen_compass: bay -> its position from this boat, compass frame
        (north' + i east', metres); heading_rad, speed_mps: this boat's compass
        heading and speed through the water along the bow; asked: bay -> the speed
        the law asks of it (asked_speeds_mps); watched: the bays of the
        formation; neighbours: this boat's neighbours in the design now; asked_any:
        the ask on whatever part of the row is seen (coverage 0; default: asked),
        which is what makes a bay watched: a boat that sees a calm formation around
        a bay from one side cannot judge it, but may watch it; off_place: bay -> how
        far it is off its place among the others seen (`off_place_m`; None: not
        used). With it a bay is calm only while in its place there, one off its
        place by cfg.off_place_m alone (off_alone: the others fitting without
        leaving another out; default off_place), not moving through the water,
        counts where its ask is not known, and one the others seen place nowhere
        (they do not fit the shape) waits unless it moves through the water. Two
        bays off at once may be a hull and a live bay that follows it: neither
        counts for being off. Returns the changes: ("disabled" | "back", bay, why)."""
        cfg = self.cfg
        if self._own_s is not None:
            dt = now_s - self._own_s
            if 0.0 < dt <= 1.0:
                self._own_water += speed_mps * dt * complex(math.cos(heading_rad), math.sin(heading_rad))
        self._own_s = now_s
        neighbours = set(neighbours)
        changes: list[tuple[str, int, str]] = []
        for bay in watched:
            if bay == self.own_id:
                continue
            state = self._bays.setdefault(bay, _Bay())
            dt = 0.0 if state.last_s is None else min(max(now_s - state.last_s, 0.0), 1.0)
            in_view = bay in seen_compass
            if in_view:
                state.track.append((now_s, self._own_water + seen_compass[bay]))
                while now_s - state.track[0][0] > cfg.window_s:
                    state.track.popleft()
                speed = self.speed_through_water_mps(bay)
                asked_mps = asked.get(bay)
                off_m = None if off_place is None else off_place.get(bay)
                powered = under_own_power(speed, asked_mps, cfg, off_m, off_alone is None or bay in off_alone)
                if off_place is not None and off_m is None and not powered:
                    powered = None       # the bays seen do not fit the shape: no view of places, it waits
                calm_mps = asked_mps if asked_any is None else asked_any.get(bay)
                if calm_mps is not None:
                    calm = calm_mps < cfg.answer_speed_mps and (
                        off_place is None or (off_m is not None and off_m < cfg.place_agree_m))
                    state.calm_s = state.calm_s + dt if calm else 0.0
                    state.armed = state.armed or (calm and state.calm_s >= cfg.calm_after_s)
                state.unseen_s = 0.0
            else:
                state.track.clear()
                speed, powered = None, None
                if bay not in neighbours:
                    state.last_s = None  # may be hidden behind a hull: its time waits
                    continue
            gap_s, state.last_s = dt, now_s
            if bay in self.disabled:
                moving = speed is not None and speed >= cfg.recover_speed_mps
                back = moving or (state.unseen_declared and in_view)
                state.moving_s = state.moving_s + gap_s if back else 0.0
                if state.moving_s >= cfg.recover_after_s:
                    self.disabled.discard(bay)
                    state.unpowered_s = state.unseen_s = state.moving_s = 0.0
                    changes.append(("back", bay, "moving through the water again" if moving else "seen again"))
                continue
            if powered:
                state.unpowered_s = 0.0
                continue
            if not state.armed:
                continue
            if now_s < self._settle_until_s:
                state.unpowered_s = state.unseen_s = 0.0
                continue
            if not in_view:
                state.unseen_s += gap_s
            elif powered is None:
                continue                 # in view but its ask not known from here: its time waits
            else:
                state.unpowered_s += gap_s
            if state.unpowered_s >= cfg.declare_after_s or state.unseen_s >= cfg.unseen_after_s:
                why = (f"not under its own power for {state.unpowered_s:.1f} s"
                       if state.unpowered_s >= cfg.declare_after_s else f"not seen for {state.unseen_s:.1f} s")
                self.disabled.add(bay)
                state.moving_s = 0.0
                state.unseen_declared = state.unpowered_s < cfg.declare_after_s
                changes.append(("disabled", bay, why))
        return changes
