"""The monitor's two sources of a page: the live bus and a finished run's logs.
Both answer `view(t)` with the same JSON (onboard/monitor/picture.py plus the
formation error over time); only the live one takes commands."""
from __future__ import annotations

import threading
import time
from typing import Any

from onboard.monitor.picture import picture
from onboard.monitor.replay import Replay
from onboard.monitor.shapes import ShapeBook
from onboard.monitor.shore_link import ShoreLink

LIVE_PERIOD_S = 0.25          # the live picture and its error series
LIVE_SERIES_POINTS = 4800     # 20 minutes of it
REPLAY_SERIES_POINTS = 2000


def _commands_view(commands) -> list[dict[str, Any]]:
    return [{"id": c.id, "command": c.command, "to": c.to, "shape": c.fields.get("shape"),
             "acks": {str(b): {"result": a["result"], "reason": a["reason"], "t_s": a["t_s"]}
                      for b, a in sorted(c.acks.items())}}
            for c in commands[-20:]]


class LiveSource:
    kind = "live"

    def __init__(self, link: ShoreLink, shapes: ShapeBook, wall_clock=time.time):
        self.link = link
        self.shapes = shapes
        self.wall = wall_clock
        self.started_wall = wall_clock()
        self._lock = threading.Lock()
        self._series: list[list[float]] = []
        self._latest: dict[str, Any] = {"boats": [], "links": [], "fit": None}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="monitor-picture", daemon=True)

    def start(self) -> None:
        self.link.open()
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2)
        self.link.close()

    def _run(self) -> None:
        while not self._stop.wait(LIVE_PERIOD_S):
            self.update()

    def update(self) -> None:
        now = self.wall()
        states, _ = self.link.snapshot()
        page = picture({b: (s, now - wall) for b, (s, wall) in states.items()}, self.shapes.get)
        with self._lock:
            self._latest = page
            if page["fit"] is not None:
                self._series.append([round(now - self.started_wall, 2), page["fit"]["error_m"]])
                del self._series[:-LIVE_SERIES_POINTS]

    def view(self, t: float | None = None) -> dict[str, Any]:
        _, commands = self.link.snapshot()
        with self._lock:
            page = dict(self._latest)
            series = list(self._series)
        page.update(source="live", fleet=self.link.fleet, now_s=round(self.wall() - self.started_wall, 2),
                    series=series, series_time="seconds since the monitor started",
                    commands=_commands_view(commands))
        return page

    def command(self, body: dict[str, Any]) -> dict[str, Any]:
        """A command from the page -> {id}; ValueError with the reason for a bad one."""
        to = body.get("to", "all")
        if to != "all" and not (isinstance(to, list) and all(isinstance(b, int) for b in to)):
            raise ValueError("to: expected \"all\" or a list of boat ids")
        sent = self.link.send(str(body.get("command")), to, body.get("shape") or None,
                              body.get("gains_file") or None)
        return {"id": sent.id}


class ReplaySource:
    kind = "replay"

    def __init__(self, replay: Replay):
        self.replay = replay
        span = max(replay.t1 - replay.t0, 1e-6)
        step = max(0.5, span / REPLAY_SERIES_POINTS)
        self.series: list[list[float]] = []
        t = replay.t0
        while t <= replay.t1 + 1e-9:
            fit = picture(replay.states_at(t), replay.shapes.get)["fit"]
            if fit is not None:
                self.series.append([round(t, 2), fit["error_m"]])
            t += step

    def start(self) -> None:
        pass

    def close(self) -> None:
        pass

    def view(self, t: float | None = None) -> dict[str, Any]:
        r = self.replay
        t = r.t1 if t is None else min(max(t, r.t0), r.t1)
        page = picture(r.states_at(t), r.shapes.get)
        page.update(source="replay", fleet=None, now_s=round(t, 2), series=self.series,
                    series_time="boat clock (s)" if r.simulated else "seconds from the first tick",
                    commands=[], replay={"t0": r.t0, "t1": r.t1, "t": t})
        return page

    def command(self, body: dict[str, Any]) -> dict[str, Any]:
        raise PermissionError("a replay takes no commands")
