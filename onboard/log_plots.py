"""Plots of one run from a boat's own log (`scarab log plot`): what the boat
believed and did, against autopilot time. The simulator's plots
(hil_sim/plots.py) draw the truth instead; these are what a field run has.

- <stem>-timeline.png: heading and its command (deg), speed and its command,
  steering and throttle, and the mode / armed / in-control / link state;
- <stem>-track.png: north against east, when the log has positions (the
  autopilot's, or the dock's EKF estimate).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _series(ticks: list[dict[str, Any]], key: str, scale: float = 1.0) -> tuple[list[float], list[float]]:
    t, v = [], []
    for r in ticks:
        value = r.get(key)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            t.append(r["t_s"])
            v.append(value * scale)
    return t, v


def _timeline(ticks: list[dict[str, Any]], path: Path, title: str) -> Path:
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    deg = 180.0 / math.pi
    for key, label in (("heading_rad", "heading"), ("heading_cmd_rad", "command")):
        axes[0].plot(*_series(ticks, key, deg), label=label, lw=1)
    axes[0].set_ylabel("heading, deg")
    for key, label in (("speed_mps", "speed over ground"), ("speed_cmd_mps", "command")):
        axes[1].plot(*_series(ticks, key), label=label, lw=1)
    axes[1].set_ylabel("m/s")
    for key in ("steering", "throttle"):
        axes[2].plot(*_series(ticks, key), label=key, lw=1)
    axes[2].set_ylabel("command, -1..1")
    t = [r["t_s"] for r in ticks]
    modes = sorted({str(r.get("mode")) for r in ticks})
    axes[3].step(t, [modes.index(str(r.get("mode"))) for r in ticks], where="post", label="mode", lw=1)
    axes[3].set_yticks(range(len(modes)), modes)
    twin = axes[3].twinx()
    for offset, key in ((0.0, "armed"), (0.05, "in_control")):
        twin.step(t, [offset + (1.0 if r.get(key) else 0.0) for r in ticks], where="post", label=key, lw=1)
    twin.step(t, [0.1 + (1.0 if r.get("link") == "up" else 0.0) for r in ticks], where="post",
              label="link up", lw=1)
    twin.set_ylim(-0.2, 1.4)
    twin.legend(loc="upper right", fontsize=8)
    axes[3].set_xlabel("autopilot time, s")
    for ax in axes[:3]:
        if ax.lines:
            ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return _save(fig, path)


def _track(ticks: list[dict[str, Any]], path: Path, title: str) -> Path | None:
    for north_key, east_key in (("north_m", "east_m"), ("est_north_m", "est_east_m")):
        points = [(r[east_key], r[north_key]) for r in ticks
                  if isinstance(r.get(north_key), (int, float)) and isinstance(r.get(east_key), (int, float))]
        if len(points) >= 2:
            break
    else:
        return None
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.plot([p[0] for p in points], [p[1] for p in points], lw=1.2)
    ax.plot(*points[0], "go", label="first")
    ax.plot(*points[-1], "rs", label="last")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"{east_key}")
    ax.set_ylabel(f"{north_key}")
    ax.legend()
    ax.grid(alpha=0.3)
    ax.set_title(title)
    return _save(fig, path)


def write_log_plots(records: list[dict[str, Any]], out_dir: Path, stem: str) -> list[Path]:
    ticks = [r for r in records if r.get("type") == "tick" and isinstance(r.get("t_s"), (int, float))]
    start = next((r for r in records if r.get("type") == "start"), {})
    title = f"boat {start.get('boat_id', '?')}, mission {start.get('mission_type', '?')}"
    if not ticks:
        return []
    written = [_timeline(ticks, out_dir / f"{stem}-timeline.png", title)]
    track = _track(ticks, out_dir / f"{stem}-track.png", title)
    if track is not None:
        written.append(track)
    return written
