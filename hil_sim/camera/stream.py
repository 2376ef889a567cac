"""The simulator's cameras on one boat, and their frames as wire.py `frame`
packets for the boat's perception stream (hil_sim/perception_server.py sends
them: server.send(header, payload)).

    rig = CameraRig(boat_id=3, cameras=[RigCamera(default_camera(), rate_hz=10)], seed=7)
    for header, payload in rig.capture_due(now_s, truths, cube):   # at each physics step
        server.send(header, payload)

A camera captures at t = phase + k / rate_hz (sim seconds); its frame is stamped
with the autopilot clock (time_boot_ms = round(t * 1000), DESIGN.md "Time") and
shows the world at that instant, the boat's own hull left out.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from hil_sim.camera.conditions import CameraConditions
from hil_sim.camera.renderer import CameraEffects, CameraRenderer
from hil_sim.camera.scene import SceneObject, body_pose, boat_object, cube_object
from hil_sim.truth import VehicleTruth
from onboard.perception.camera_model import CameraInfo
from onboard.perception.frame import Frame, frame_to_packet_parts
from onboard.perception.tag_layout import CubePlacement, TaggedBox


@dataclass(frozen=True)
class RigCamera:
    camera: CameraInfo
    rate_hz: float = 10.0
    phase_s: float = 0.0
    effects: CameraEffects = field(default_factory=CameraEffects)
    supersample: int = 4

    def __post_init__(self) -> None:
        if not (0.0 < self.rate_hz <= 120.0):
            raise ValueError(f"camera {self.camera.name!r}: rate_hz must be in (0, 120], got {self.rate_hz}")


def scene_objects(truths: dict[int, VehicleTruth], cube: CubePlacement | None = None,
                  cube_layout: TaggedBox | None = None, boat_length_m: float = 1.2,
                  boat_beam_m: float = 0.5, boat_layouts: dict[int, TaggedBox] | None = None,
                  patches: list | None = None) -> list:
    """What the cameras see at one instant: the flat patches on the water (obstacles,
    scene.obstacle_patches), the cube (if any) and every boat."""
    objects = list(patches or [])
    if cube is not None:
        objects.append(cube_object(cube, cube_layout))
    for boat_id, truth in sorted(truths.items()):
        layout = None if boat_layouts is None else boat_layouts.get(boat_id)
        objects.append(boat_object(boat_id, truth, boat_length_m, boat_beam_m, layout))
    return objects


def effects_under(effects: CameraEffects, conditions: CameraConditions) -> CameraEffects:
    """A camera's own effects in these conditions: its read noise raised to the
    conditions' (never lowered), dimmed to their light level, in their fog, glare
    and dirt."""
    if conditions.clear:
        return effects
    out = replace(effects, fog_visibility_m=conditions.fog_visibility_m,
                  read_noise_dn=max(effects.read_noise_dn, conditions.noise_sigma_dn),
                  glare_intensity=conditions.glare_intensity, sun_azimuth_deg=conditions.sun_azimuth_deg,
                  sun_elevation_deg=conditions.sun_elevation_deg, dirt_coverage=conditions.dirt_coverage)
    if conditions.light_level < 1.0:
        out = out.dimmed(effects.light_level * conditions.light_level)
    return out


class CameraRig:
    def __init__(self, boat_id: int, cameras: list[RigCamera], seed: int = 0):
        names = [c.camera.name for c in cameras]
        if len(set(names)) != len(names):
            raise ValueError(f"boat {boat_id}: camera names must differ, got {names}")
        self.boat_id = boat_id
        self.cameras = list(cameras)
        self.renderers = [CameraRenderer(c.camera, c.effects, c.supersample, seed=seed * 1009 + i)
                          for i, c in enumerate(cameras)]
        self._rng = np.random.default_rng(seed)
        self._next_index = [0 for _ in cameras]

    def set_conditions(self, conditions: CameraConditions) -> None:
        """Every camera of the rig in these conditions (CLEAR: its own effects)."""
        for i, renderer in enumerate(self.renderers):
            wanted = effects_under(self.cameras[i].effects, conditions)
            if renderer.effects != wanted:
                self.renderers[i] = renderer.with_effects(wanted)

    def due(self, now_s: float) -> list[int]:
        """Indices of the cameras with a capture at or before now_s not yet taken."""
        out = []
        for i, c in enumerate(self.cameras):
            if c.phase_s + self._next_index[i] / c.rate_hz <= now_s + 1e-9:
                out.append(i)
        return out

    def capture(self, index: int, now_s: float, own: VehicleTruth, objects: list[SceneObject]) -> Frame:
        """Render camera `index` at now_s (and skip any captures it has fallen behind on)."""
        c = self.cameras[index]
        self._next_index[index] = max(self._next_index[index] + 1,
                                      int(math.floor((now_s - c.phase_s) * c.rate_hz + 1e-9)) + 1)
        T_world_body = body_pose(own.north_m, own.east_m, own.heading_rad)
        image = self.renderers[index].render(T_world_body, objects, own.yaw_rate_radps, self.boat_id, self._rng)
        return Frame(image, int(round(now_s * 1000.0)), c.camera)

    def capture_due(self, now_s: float, truths: dict[int, VehicleTruth], cube: CubePlacement | None = None,
                    objects: list[SceneObject] | None = None) -> list[tuple[dict, bytes]]:
        """(header, payload) of every frame due at now_s."""
        due = self.due(now_s)
        if not due:
            return []
        if objects is None:
            objects = scene_objects(truths, cube)
        own = truths[self.boat_id]
        return [frame_to_packet_parts(self.capture(i, now_s, own, objects)) for i in due]
