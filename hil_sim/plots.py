"""Plots of a run, from its logs (like the paper's Figure 7 for a line run)."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hil_sim.faults import disabled_bays  # noqa: E402
from hil_sim.path_geometry import locate_on_path  # noqa: E402
from hil_sim.run_log import read_run_log  # noqa: E402
from hil_sim.scenario import Scenario  # noqa: E402

BOAT_COLOURS = ["#d62728", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22"]


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _by_boat(steps):
    tracks: dict[int, list[dict]] = {}
    for record in steps:
        tracks.setdefault(record["boat"], []).append(record)
    return tracks


def plot_track(scenario: Scenario, out_dir: Path) -> Path:
    """Track over the water with wind (cyan) and current (white) arrows. Axes are
    east (x) and north (y) so the picture reads like a map."""
    steps, _ = read_run_log(out_dir / "sim.jsonl")
    tracks = _by_boat(steps)
    east = [r["east_m"] for r in steps] or [0.0]
    north = [r["north_m"] for r in steps] or [0.0]
    for spec in scenario.boats:
        for n, e in spec.boat_config.get("mission", {}).get("waypoints_ned_m", []):
            north.append(n)
            east.append(e)
    pad = 15.0
    e_lo, e_hi = min(east) - pad, max(east) + pad
    n_lo, n_hi = min(north) - pad, max(north) + pad
    # equal scale on both axes, but keep the narrow axis at least 60 m wide
    e_mid, half_e = (e_lo + e_hi) / 2, max((e_hi - e_lo) / 2, 30.0)
    e_lo, e_hi = e_mid - half_e, e_mid + half_e

    fig, ax = plt.subplots(figsize=(6.5, 9))
    ax.set_facecolor("#1f4e79")
    _wave_contours(ax, scenario, steps, (e_lo, e_hi), (n_lo, n_hi))
    grid_e, grid_n = np.meshgrid(np.linspace(e_lo + 5, e_hi - 5, 6), np.linspace(n_lo + 5, n_hi - 5, 9))
    mean_wind = np.mean([r["wind_ned_mps"] for r in steps], axis=0) if steps else np.zeros(2)
    mean_current = np.mean([r["current_ned_mps"] for r in steps], axis=0) if steps else np.zeros(2)
    wind_speed = float(np.hypot(*mean_wind))
    current_speed = float(np.hypot(*mean_current))
    if wind_speed > 0:
        ax.quiver(grid_e, grid_n, np.full_like(grid_e, mean_wind[1]), np.full_like(grid_n, mean_wind[0]),
                  color="cyan", alpha=0.8, scale=wind_speed * 12, width=0.006,
                  label=f"wind {wind_speed:.1f} m/s (mean)")
    if current_speed > 0:
        ax.quiver(grid_e + 4, grid_n + 4, np.full_like(grid_e, mean_current[1]),
                  np.full_like(grid_n, mean_current[0]), color="white", alpha=0.7,
                  scale=current_speed * 16, width=0.004, label=f"current {current_speed:.2f} m/s (mean)")
    for spec in scenario.boats:
        waypoints = spec.boat_config.get("mission", {}).get("waypoints_ned_m")
        if waypoints:
            ax.plot([w[1] for w in waypoints], [w[0] for w in waypoints], "--", color="#dddddd",
                    linewidth=1, label="planned path" if spec is scenario.boats[0] else None)
    for k, obstacle in enumerate(scenario.obstacles):
        outline = obstacle.outline_ned_m()
        ax.fill([e for _, e in outline], [n for n, _ in outline], color="#d8c08a", zorder=1,
                label="obstacles" if k == 0 else None)
    disabled = disabled_bays(scenario.faults)
    for index, (boat_id, track) in enumerate(sorted(tracks.items())):
        colour = BOAT_COLOURS[index % len(BOAT_COLOURS)]
        at_s = disabled.get(boat_id)
        live = track if at_s is None else [r for r in track if r["t"] <= at_s]
        ax.plot([r["east_m"] for r in live], [r["north_m"] for r in live], color=colour,
                linewidth=2, label=f"boat {boat_id} track")
        ax.plot(track[0]["east_m"], track[0]["north_m"], "o", color=colour)
        if at_s is not None and live:
            # a disabled hull: where it stopped, and its drift from there
            drift = [r for r in track if r["t"] >= at_s]
            ax.plot([r["east_m"] for r in drift], [r["north_m"] for r in drift], ":", color=colour,
                    linewidth=2, label=f"boat {boat_id} drifting, disabled at {at_s:g} s")
            ax.plot(live[-1]["east_m"], live[-1]["north_m"], "X", color="red", markersize=11,
                    markeredgecolor="black")
    ax.set_xlim(e_lo, e_hi)
    ax.set_ylim(n_lo, n_hi)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(f"{scenario.name}: track over the water")
    ax.legend(loc="lower right", fontsize=8, facecolor="#dddddd")
    return _save(fig, out_dir / "track.png")


def _wave_contours(ax, scenario: Scenario, steps, east_range, north_range) -> None:
    """White crest lines of the sea surface at the end of the run (the same
    seeded sea the boats sailed in), like the paper's Figure 7."""
    from hil_sim.physics.environment import Environment, environment_config_from_mapping

    config = environment_config_from_mapping(scenario.environment)
    if config.wave_hs_m <= 0:
        return
    environment = Environment(config, seed=scenario.seed)
    t_end = steps[-1]["t"] if steps else 0.0
    # about 4 points per metre across a ~10 m wavelength, enough for smooth crests
    east = np.linspace(*east_range, int((east_range[1] - east_range[0]) * 2) + 2)
    north = np.linspace(*north_range, int((north_range[1] - north_range[0]) * 2) + 2)
    elevation = np.array([[environment.wave_elevation_m(t_end, n, e) for e in east] for n in north])
    ax.contour(east, north, elevation, levels=[float(elevation.std())], colors="white",
               linewidths=0.5, alpha=0.35)


def plot_cross_track(scenario: Scenario, out_dir: Path, settle_along_track_m: float) -> Path:
    steps, _ = read_run_log(out_dir / "sim.jsonl")
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for index, (boat_id, track) in enumerate(sorted(_by_boat(steps).items())):
        spec = next(b for b in scenario.boats if b.boat_id == boat_id)
        waypoints = spec.boat_config["mission"]["waypoints_ned_m"]
        positions = [locate_on_path(waypoints, r["north_m"], r["east_m"]) for r in track]
        ax.plot([p.along_track_m for p in positions], [p.cross_track_m for p in positions],
                color=BOAT_COLOURS[index % len(BOAT_COLOURS)], label=f"boat {boat_id}")
    ax.axvline(settle_along_track_m, color="grey", linestyle=":", label="settled from here")
    ax.axhline(0.0, color="black", linewidth=0.5)
    ax.set_xlabel("along track (m)")
    ax.set_ylabel("cross track (m, + starboard)")
    ax.set_title(f"{scenario.name}: cross-track error")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, out_dir / "cross_track.png")


def plot_formation_errors(scenario: Scenario, out_dir: Path) -> Path:
    """Per-agent errors e_f,i (coloured), their mean e_f (red) and the threshold
    (dashed) against time, like the paper's Figures 8 and 10."""
    from hil_sim.metrics import DEFAULT_TOLERANCE_M, formation_timeline

    steps, _ = read_run_log(out_dir / "sim.jsonl")
    shape, times, e_f, per_agent, _ = formation_timeline(scenario, steps)
    tolerance = float(scenario.metrics.get("tolerance_m", DEFAULT_TOLERANCE_M))
    fig, ax = plt.subplots(figsize=(8, 4))
    per_agent = np.array(per_agent) if per_agent else np.zeros((0, shape.n))
    for k, boat_id in enumerate(shape.ids):
        ax.plot(times, per_agent[:, k], linewidth=1, alpha=0.8, label=f"boat {boat_id}")
    ax.plot(times, e_f, color="red", linewidth=2.2, label="mean $e_f$")
    ax.axhline(tolerance, color="black", linestyle="--", linewidth=1, label=f"threshold {tolerance:g} m")
    ax.set_yscale("log")
    ax.set_xlabel("sim time (s)")
    ax.set_ylabel("formation error (m)")
    ax.set_title(f"{scenario.name}: per-agent error $e_{{f,i}}$ and mean $e_f$")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=2 if shape.n <= 10 else 4, loc="upper right")
    return _save(fig, out_dir / "formation_error.png")


def plot_formation_snapshots(scenario: Scenario, out_dir: Path) -> Path:
    """The swarm at the start, halfway and at the end (the paper's Figures 1 and
    9), with sensed pairs and the desired shape fitted to the final positions."""
    from hil_sim.metrics import DEFAULT_HULL_RADIUS_M, formation_timeline, spares_scoring
    from onboard.formation.metrics import fit_shape, ne_to_plane

    steps, _ = read_run_log(out_dir / "sim.jsonl")
    shape, times, _, _, positions = formation_timeline(scenario, steps)
    headings: dict[float, dict[int, float]] = {}
    for record in steps:
        headings.setdefault(record["t"], {})[record["boat"]] = record["heading_rad"]
    hull_radius = float(scenario.metrics.get("hull_radius_m", DEFAULT_HULL_RADIUS_M))
    disabled = disabled_bays(scenario.faults)
    picks = [0, len(times) // 2, len(times) - 1] if times else []
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.6))
    pairs = shape.sensed_pairs()
    for ax, pick, label in zip(axes, picks, ("start", "middle", "end")):
        frame = positions[pick]
        ax.set_facecolor("#dce9f5")
        for i, j in pairs:
            ax.plot(frame[[i, j], 1], frame[[i, j], 0], color="#7f7f7f", linewidth=0.6, zorder=1)
        if label == "end":
            # a shape with spares: the places filled, by the bays in them
            part = spares_scoring(scenario, shape)(times[pick]) if shape.spares else shape
            rows = [shape.index_of(b) for b in part.ids]
            fitted, _, _ = fit_shape(ne_to_plane(frame[rows]), part.positions_m)
            ax.plot(fitted.real, fitted.imag, "x", color="black", markersize=7, label="desired (fitted)")
        for k, boat_id in enumerate(shape.ids):
            north, east = frame[k]
            heading = headings.get(times[pick], {}).get(boat_id, 0.0)
            ax.add_patch(plt.Circle((east, north), hull_radius, color=BOAT_COLOURS[k % len(BOAT_COLOURS)],
                                    alpha=0.75, zorder=2))
            ax.arrow(east, north, 1.2 * hull_radius * math.sin(heading), 1.2 * hull_radius * math.cos(heading),
                     head_width=0.25, color="black", zorder=3, length_includes_head=True)
            ax.annotate(str(boat_id), (east, north), fontsize=7, ha="center", va="center", zorder=4)
            if disabled.get(boat_id, math.inf) <= times[pick]:
                ax.plot(east, north, "X", color="red", markersize=12, markeredgecolor="black", zorder=5,
                        label="disabled" if boat_id == min(b for b in disabled if disabled[b] <= times[pick])
                        else None)
        ax.set_aspect("equal")
        ax.margins(0.15)
        ax.set_title(f"{label}: t = {times[pick]:.1f} s")
        ax.set_xlabel("east (m)")
        ax.set_ylabel("north (m)")
        if label == "end":
            ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(f"{scenario.name}: {shape.n} boats")
    return _save(fig, out_dir / "formation_snapshots.png")


def write_plots(scenario: Scenario, out_dir: Path) -> list[Path]:
    paths = [plot_track(scenario, out_dir)]
    if scenario.metrics.get("kind") == "formation":
        paths += [plot_formation_errors(scenario, out_dir), plot_formation_snapshots(scenario, out_dir)]
    if scenario.metrics.get("kind", "line") == "line":
        from hil_sim.metrics_line import line_scoring
        settle, _ = line_scoring(scenario)
        paths.append(plot_cross_track(scenario, out_dir, settle))
    return paths



