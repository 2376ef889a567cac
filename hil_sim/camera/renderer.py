"""Renders what one camera sees: water and sky with a horizon, flat patches on the
water (sandbars, hazards), and tagged boxes (the docking cube, the boats) with
AprilTag 36h11 tags, in painter's order.

Geometry is exact pinhole projection (onboard/perception/camera_model.py);
distortion, when the camera has it, is applied afterwards by remapping an ideal
pinhole canvas (a little larger than the image, so barrel distortion has
something to pull in). Frames: world NED -> body (T_world_body) -> camera
(OpenCV, through the mount) -> pixels (OpenCV pixel-centre convention).

Speed is the point of the design (a swarm run renders 6 boats x a few cameras
at 5-10 Hz and must still run at half real time on two cores):
- the background depends only on the camera's roll and pitch in the world,
  which are fixed for a 3-DOF boat, so it is computed once per camera and cached;
- box faces are flat polygons (cv2.fillPoly, anti-aliased, sub-pixel vertices);
- each tag is warped with cv2.warpPerspective only over its own bounding box, at
  `supersample` x the resolution, then area-averaged back (cv2.INTER_AREA): the
  pixel values along a tag's edges are then its area coverage to about
  1/supersample^2, which puts the corners right to a small fraction of a pixel;
- sensor noise comes from a pre-drawn bank of unit normals read at a random
  offset each frame instead of drawing 10^6 normals per frame.

Between the scene and the sensor sits the lens (hil_sim/camera/lens.py): sun
glare and a dirty lens, when the effects ask for them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from hil_sim.camera.lens import add_glare, add_smudges, smudge_mask, sun_direction_ned
from hil_sim.camera.scene import Appearance, FlatPatch, SceneObject
from hil_sim.camera.tag_texture import CELLS_BLACK_SQUARE, CELLS_WITH_BORDER, TEXELS_PER_CELL, tag_texture
from onboard.perception.camera_model import CameraInfo, CameraIntrinsics
from onboard.perception.geometry import Pose
from onboard.perception.tag_layout import FACE_NORMALS_OBJ, TaggedBox, TagPlacement, tag_corners_in_tag

NEAR_PLANE_M = 0.05
# Bigger tags need fewer sub-samples for the same relative accuracy; capping the
# supersampled patch keeps a tag 2 m away from costing 10+ ms. (Measured: the
# rendered edges sit within 0.01-0.07 px of the true ones at 2-12 m, with this cap.)
MAX_SUPERSAMPLED_PATCH_PX = 512
_NOISE_BANK_MARGIN_PX = 64


# -ln(0.02): Koschmieder's visibility is where the contrast falls to 2 %
FOG_CONTRAST_THRESHOLD_LN = 3.912
# where the water and sky behind the objects take the fog
FOG_BACKGROUND_M = 30.0
# the most an auto-exposure's analogue and digital gain give (24 dB): darker than
# 1/16 of daylight, the image itself goes dark
MAX_GAIN = 16.0


def fogged(appearance: Appearance, transmission: float, fog_gray: int) -> Appearance:
    """An object's radiances as seen through fog of this transmission."""
    def blend(gray: int) -> int:
        return int(round(transmission * gray + (1.0 - transmission) * fog_gray))
    return replace(appearance, face_gray=blend(appearance.face_gray), tag_white=blend(appearance.tag_white),
                   tag_black=blend(appearance.tag_black), top_gray=blend(appearance.top_gray))


@dataclass(frozen=True)
class CameraEffects:
    """Sensor and exposure model. Output grey = gain * (L * scene * jitter + noise),
    with noise sd = sqrt(read^2 + shot * L * scene) (read noise plus photon shot
    noise, in pre-gain grey levels), L = light_level, jitter ~ N(1, exposure_jitter)
    per frame. Motion blur integrates the image motion of the camera's rotation
    (yaw rate) over the exposure. Low light is a small L with the gain that brings
    the image back up (`dimmed`): the signal falls by L, its shot noise by sqrt(L)
    and the read noise not at all, so the gain lifts the noise more than the image.
    Sun glare (`glare_intensity`, from `sun_azimuth_deg` / `sun_elevation_deg`) and
    a dirty lens (`dirt_coverage`, the fraction of the image under smudges) are the
    lens's (hil_sim/camera/lens.py)."""

    exposure_s: float = 0.004
    read_noise_dn: float = 1.5
    shot_noise_dn2_per_dn: float = 0.03
    exposure_jitter: float = 0.02
    light_level: float = 1.0
    gain: float = 1.0
    # Fog (Koschmieder): an object at distance d keeps a fraction t = exp(-3.912 d / V)
    # of its radiance and takes (1 - t) of the fog's own grey; V is the meteorological
    # visibility (t = 2 % there). The water and sky behind take the fog at
    # FOG_BACKGROUND_M. inf: clear air.
    fog_visibility_m: float = math.inf
    fog_gray: int = 200
    glare_intensity: float = 0.0
    sun_azimuth_deg: float = 0.0
    sun_elevation_deg: float = 10.0
    dirt_coverage: float = 0.0

    def __post_init__(self) -> None:
        for name in ("exposure_s", "read_noise_dn", "shot_noise_dn2_per_dn", "exposure_jitter"):
            if not (getattr(self, name) >= 0.0 and math.isfinite(getattr(self, name))):
                raise ValueError(f"camera effects {name} must be >= 0, got {getattr(self, name)}")
        if not (0.0 < self.light_level <= 1.0):
            raise ValueError(f"camera effects light_level must be in (0, 1], got {self.light_level}")
        if not (self.gain > 0.0 and math.isfinite(self.gain)):
            raise ValueError(f"camera effects gain must be > 0, got {self.gain}")
        if not self.fog_visibility_m > 0.0:
            raise ValueError(f"camera effects fog_visibility_m must be > 0, got {self.fog_visibility_m}")
        if not 0 <= self.fog_gray <= 255:
            raise ValueError(f"camera effects fog_gray must be 0..255, got {self.fog_gray}")
        if not (self.glare_intensity >= 0.0 and math.isfinite(self.glare_intensity)):
            raise ValueError(f"camera effects glare_intensity must be >= 0, got {self.glare_intensity}")
        if not 0.0 <= self.dirt_coverage <= 1.0:
            raise ValueError(f"camera effects dirt_coverage must be in [0, 1], got {self.dirt_coverage}")
        if not -90.0 <= self.sun_elevation_deg <= 90.0:
            raise ValueError(f"camera effects sun_elevation_deg must be in [-90, 90], got {self.sun_elevation_deg}")

    def fog_transmission(self, distance_m: float) -> float:
        """The fraction of an object's radiance that reaches the camera through the fog."""
        if math.isinf(self.fog_visibility_m):
            return 1.0
        return math.exp(-FOG_CONTRAST_THRESHOLD_LN * distance_m / self.fog_visibility_m)

    @staticmethod
    def ideal() -> "CameraEffects":
        return CameraEffects(exposure_s=0.0, read_noise_dn=0.0, shot_noise_dn2_per_dn=0.0, exposure_jitter=0.0)

    def dimmed(self, light_level: float) -> "CameraEffects":
        """These effects in light_level of daylight, with the auto-exposure's gain
        (1 / light_level, up to MAX_GAIN) bringing the image back up."""
        return replace(self, light_level=light_level, gain=min(1.0 / light_level, MAX_GAIN))

    @staticmethod
    def low_light() -> "CameraEffects":
        """Dusk: 15 % of daylight, gain 3 (net image at 45 % brightness, noise x3), and a
        longer exposure (more motion blur)."""
        return CameraEffects(exposure_s=0.02, read_noise_dn=2.5, shot_noise_dn2_per_dn=0.03,
                             exposure_jitter=0.03, light_level=0.15, gain=3.0)


def _clip_polygon_near(points_cam: np.ndarray, near_m: float) -> np.ndarray:
    """Sutherland-Hodgman clip of a 3-D polygon to z >= near (camera frame)."""
    out = []
    n = len(points_cam)
    for i in range(n):
        a, b = points_cam[i], points_cam[(i + 1) % n]
        a_in, b_in = a[2] >= near_m, b[2] >= near_m
        if a_in:
            out.append(a)
        if a_in != b_in:
            s = (near_m - a[2]) / (b[2] - a[2])
            out.append(a + s * (b - a))
    return np.array(out).reshape(-1, 3)


def _clip_polygon_rect(points_px: np.ndarray, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """Sutherland-Hodgman clip of a 2-D polygon to a rectangle (keeps fillPoly's
    fixed-point coordinates in range when a vertex projects far outside)."""
    poly = [tuple(p) for p in points_px]
    for axis, bound, keep_greater in ((0, x0, True), (0, x1, False), (1, y0, True), (1, y1, False)):
        if not poly:
            break
        src, poly = poly, []
        for i in range(len(src)):
            a, b = src[i], src[(i + 1) % len(src)]
            a_in = a[axis] >= bound if keep_greater else a[axis] <= bound
            b_in = b[axis] >= bound if keep_greater else b[axis] <= bound
            if a_in:
                poly.append(a)
            if a_in != b_in:
                s = (bound - a[axis]) / (b[axis] - a[axis])
                poly.append((a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])))
    return np.array(poly, dtype=float).reshape(-1, 2)


def _line_kernel(dx_px: float, dy_px: float) -> np.ndarray:
    """A normalised line-spread kernel for motion blur along (dx, dy) pixels."""
    length = math.hypot(dx_px, dy_px)
    half = int(math.ceil(max(abs(dx_px), abs(dy_px)) / 2.0)) + 1
    size = 2 * half + 1
    kernel = np.zeros((size, size), np.float32)
    steps = max(8, int(length * 8))
    for s in np.linspace(-0.5, 0.5, steps):
        x, y = half + s * dx_px, half + s * dy_px
        ix, iy = int(math.floor(x)), int(math.floor(y))
        fx, fy = x - ix, y - iy
        kernel[iy, ix] += (1 - fx) * (1 - fy)
        kernel[iy, ix + 1] += fx * (1 - fy)
        kernel[iy + 1, ix] += (1 - fx) * fy
        kernel[iy + 1, ix + 1] += fx * fy
    return kernel / kernel.sum()


@dataclass
class CameraRenderer:
    camera: CameraInfo
    effects: CameraEffects = field(default_factory=CameraEffects)
    supersample: int = 4
    seed: int = 0
    # Sunlight on the box faces: a face whose outward normal points at the sun's
    # azimuth gets full light, one facing away `ambient`; keeps face edges visible.
    sun_azimuth_rad: float = 0.8
    ambient: float = 0.75

    def __post_init__(self) -> None:
        if not (0.0 < self.ambient <= 1.0):
            raise ValueError(f"ambient must be in (0, 1], got {self.ambient}")
        if not (1 <= self.supersample <= 8):
            raise ValueError(f"supersample must be 1..8, got {self.supersample}")
        intr = self.camera.intrinsics
        self.width_px, self.height_px = intr.width_px, intr.height_px
        self._rng = np.random.default_rng(self.seed)
        self._setup_canvas(intr)
        bank_rng = np.random.default_rng(self.seed + 7919)
        self._noise_bank = bank_rng.standard_normal(
            (self.height_px + _NOISE_BANK_MARGIN_PX, self.width_px + _NOISE_BANK_MARGIN_PX)).astype(np.float32)
        self._background_cache: dict[tuple, np.ndarray] = {}
        self._smudges: tuple[float, np.ndarray] | None = None      # (coverage, mask): the lens's dirt
        self._texture_corners = np.array(
            [[-0.5, -0.5], [TEXELS_PER_CELL * CELLS_WITH_BORDER - 0.5, -0.5],
             [TEXELS_PER_CELL * CELLS_WITH_BORDER - 0.5, TEXELS_PER_CELL * CELLS_WITH_BORDER - 0.5],
             [-0.5, TEXELS_PER_CELL * CELLS_WITH_BORDER - 0.5]], np.float32)

    # ------------------------------------------------------------------ canvas

    def _setup_canvas(self, intr: CameraIntrinsics) -> None:
        """The ideal pinhole canvas everything is drawn on; with distortion, also the
        remap from output pixels to canvas pixels."""
        self._maps = None
        pad_x = pad_y = 0
        if intr.has_distortion:
            u, v = np.meshgrid(np.arange(intr.width_px, dtype=np.float64), np.arange(intr.height_px, dtype=np.float64))
            pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
            # iterate to convergence: the default 5 fixed iterations leave visible errors
            # towards the corners under strong distortion (OpenCV's own note)
            criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)
            if hasattr(cv2, "undistortPointsIter"):           # OpenCV 4.x
                normalised = cv2.undistortPointsIter(pts, intr.K, intr.dist_coeffs, None, None, criteria)
            else:                                             # OpenCV 5: criteria is an argument
                normalised = cv2.undistortPoints(pts, intr.K, intr.dist_coeffs, None, None, criteria=criteria)
            ideal = normalised.reshape(-1, 2) * [intr.fx_px, intr.fy_px] + [intr.cx_px, intr.cy_px]
            limit_x, limit_y = intr.width_px, intr.height_px      # a sanity cap on the padding
            pad_x = int(min(limit_x, math.ceil(max(0.0, -ideal[:, 0].min(), ideal[:, 0].max() - intr.width_px + 1)))) + 2
            pad_y = int(min(limit_y, math.ceil(max(0.0, -ideal[:, 1].min(), ideal[:, 1].max() - intr.height_px + 1)))) + 2
            map_x = (ideal[:, 0] + pad_x).reshape(intr.height_px, intr.width_px).astype(np.float32)
            map_y = (ideal[:, 1] + pad_y).reshape(intr.height_px, intr.width_px).astype(np.float32)
            self._maps = (map_x, map_y)
        self.canvas_K = np.array([[intr.fx_px, 0.0, intr.cx_px + pad_x], [0.0, intr.fy_px, intr.cy_px + pad_y],
                                  [0.0, 0.0, 1.0]])
        self.canvas_size = (intr.width_px + 2 * pad_x, intr.height_px + 2 * pad_y)   # (w, h)

    def _project_canvas(self, points_cam: np.ndarray) -> np.ndarray:
        K = self.canvas_K
        p = np.asarray(points_cam, dtype=float)
        return np.stack([K[0, 0] * p[:, 0] / p[:, 2] + K[0, 2], K[1, 1] * p[:, 1] / p[:, 2] + K[1, 2]], axis=1)

    def _background(self, R_world_cam: np.ndarray) -> np.ndarray:
        """Sky and water for a camera attitude; only the world-down components of the
        camera axes matter, so a 3-DOF boat's camera hits the cache every frame."""
        down_row = R_world_cam[2, :]            # world "down" component of each camera axis
        key = tuple(np.round(down_row, 5))
        cached = self._background_cache.get(key)
        if cached is not None:
            return cached
        w, h = self.canvas_size
        K = self.canvas_K
        xn = ((np.arange(w) - K[0, 2]) / K[0, 0]).astype(np.float32)
        yn = ((np.arange(h) - K[1, 2]) / K[1, 1]).astype(np.float32)
        down = down_row[0] * xn[None, :] + down_row[1] * yn[:, None] + np.float32(down_row[2])
        norm = np.sqrt(xn[None, :] ** 2 + yn[:, None] ** 2 + 1.0)
        sin_elevation = -down / norm                      # > 0 above the horizon
        sky = 228.0 - 50.0 * np.sqrt(np.clip(sin_elevation, 0.0, 1.0))   # hazy at the horizon
        depression = np.clip(-sin_elevation, 0.0, 1.0)
        water = 80.0 + 70.0 * np.exp(-depression / 0.03)  # grazing reflection of the sky far off
        ripple_rng = np.random.default_rng(self.seed + 104729)
        ripples = ripple_rng.normal(0.0, 6.0, (h // 8 + 2, w // 8 + 2)).astype(np.float32)
        ripples = cv2.resize(ripples, (w, h), interpolation=cv2.INTER_CUBIC)[:h, :w]
        water = water + ripples * np.clip(depression * 20.0, 0.0, 1.0)
        # a one-pixel-soft horizon: blend by the elevation angle measured in pixels
        t = np.clip(0.5 + sin_elevation * K[1, 1], 0.0, 1.0)
        image = np.clip(t * sky + (1.0 - t) * water, 0, 255).astype(np.uint8)
        if len(self._background_cache) > 64:
            self._background_cache.clear()
        self._background_cache[key] = image
        return image

    # ------------------------------------------------------------------ geometry

    def camera_pose(self, T_world_body: Pose) -> Pose:
        """T_world_cam."""
        return T_world_body @ self.camera.mount.T_body_cam

    def project_tag(self, T_world_body: Pose, obj: SceneObject, tag: TagPlacement) -> np.ndarray | None:
        """Ground truth: the tag's black-square corners (TL, TR, BR, BL) in output pixels
        (OpenCV convention, distortion applied), or None if the tag faces away, is
        behind the camera or not wholly inside the image. Ignores occlusion."""
        T_cam_obj = self.camera_pose(T_world_body).inverse() @ obj.T_world_obj
        corners_cam = T_cam_obj.apply(tag.corners_obj)
        normal_cam = T_cam_obj.R @ tag.T_obj_tag.R[:, 2]
        if np.any(corners_cam[:, 2] < NEAR_PLANE_M) or float(normal_cam @ corners_cam.mean(axis=0)) >= 0.0:
            return None
        px = self.camera.intrinsics.project(corners_cam)
        w, h = self.width_px, self.height_px
        if np.any(px[:, 0] < -0.5) or np.any(px[:, 0] > w - 0.5) or np.any(px[:, 1] < -0.5) or np.any(px[:, 1] > h - 0.5):
            return None
        return px

    def visible_tags(self, T_world_body: Pose, objects: list[SceneObject],
                     own_boat_id: int | None = None) -> dict[int, np.ndarray]:
        """project_tag for every tag of every object (no occlusion test)."""
        out = {}
        for obj in objects:
            if isinstance(obj, FlatPatch) or (own_boat_id is not None and obj.boat_id == own_boat_id):
                continue
            for tag in obj.box.tags:
                px = self.project_tag(T_world_body, obj, tag)
                if px is not None:
                    out[tag.tag_id] = px
        return out

    # ------------------------------------------------------------------ drawing

    def _fill_polygon(self, canvas: np.ndarray, points_cam: np.ndarray, gray: int) -> None:
        clipped = _clip_polygon_near(points_cam, NEAR_PLANE_M)
        if len(clipped) < 3:
            return
        w, h = self.canvas_size
        px = _clip_polygon_rect(self._project_canvas(clipped), -4.0, -4.0, w + 3.0, h + 3.0)
        if len(px) < 3:
            return
        cv2.fillPoly(canvas, [np.round(px * 16.0).astype(np.int32)], int(gray), lineType=cv2.LINE_AA, shift=4)

    def _face_shade(self, obj: SceneObject, face: int) -> float:
        normal_world = obj.T_world_obj.R @ FACE_NORMALS_OBJ[face]
        azimuth = math.atan2(normal_world[1], normal_world[0])
        light = max(0.0, math.cos(azimuth - self.sun_azimuth_rad))
        return round((self.ambient + (1.0 - self.ambient) * light) * 32.0) / 32.0   # few texture variants

    def _draw_tag(self, canvas: np.ndarray, T_cam_obj: Pose, tag: TagPlacement, obj: SceneObject,
                  shade: float = 1.0) -> None:
        border_size = tag.size_m * CELLS_WITH_BORDER / CELLS_BLACK_SQUARE
        corners_cam = T_cam_obj.apply(tag.T_obj_tag.apply(tag_corners_in_tag(border_size)))
        if np.any(corners_cam[:, 2] < NEAR_PLANE_M):
            return
        px = self._project_canvas(corners_cam)
        w, h = self.canvas_size
        u0 = max(0, int(math.floor(px[:, 0].min())) - 1)
        v0 = max(0, int(math.floor(px[:, 1].min())) - 1)
        u1 = min(w, int(math.ceil(px[:, 0].max())) + 2)
        v1 = min(h, int(math.ceil(px[:, 1].max())) + 2)
        if u1 <= u0 or v1 <= v0:
            return
        bw, bh = u1 - u0, v1 - v0
        s = max(1, min(self.supersample, MAX_SUPERSAMPLED_PATCH_PX // max(bw, bh)))
        patch = canvas[v0:v1, u0:u1]
        big = cv2.resize(patch, (bw * s, bh * s), interpolation=cv2.INTER_NEAREST) if s > 1 else patch.copy()
        # output pixel u covers [u - 0.5, u + 0.5]; its s x s sub-pixels start at s * (u - u0)
        dst = (s * (px - [u0, v0] + 0.5) - 0.5).astype(np.float32)
        H = cv2.getPerspectiveTransform(self._texture_corners, dst)
        texture = tag_texture(tag.tag_id, int(round(obj.appearance.tag_white * shade)),
                              int(round(obj.appearance.tag_black * shade)))
        cv2.warpPerspective(texture, H, (bw * s, bh * s), dst=big, flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_TRANSPARENT)
        canvas[v0:v1, u0:u1] = cv2.resize(big, (bw, bh), interpolation=cv2.INTER_AREA) if s > 1 else big

    def _draw_object(self, canvas: np.ndarray, T_cam_world: Pose, obj: SceneObject) -> None:
        T_cam_obj = T_cam_world @ obj.T_world_obj
        box: TaggedBox = obj.box
        cam_in_obj = T_cam_obj.inverse().t
        tags_by_face = {t.face: t for t in box.tags}
        for face in range(4):
            centre = box.face_centre_obj(face)
            normal = centre.copy()
            normal[2] = 0.0
            if float(normal @ (cam_in_obj - centre)) <= 0.0:
                continue                               # faces away from the camera
            shade = self._face_shade(obj, face)
            self._fill_polygon(canvas, T_cam_obj.apply(box.face_corners_obj(face)),
                               int(round(obj.appearance.face_gray * shade)))
            tag = tags_by_face.get(face)
            if tag is not None:
                self._draw_tag(canvas, T_cam_obj, tag, obj, shade)
        if cam_in_obj[2] < -box.height_m:              # camera above the top face
            self._fill_polygon(canvas, T_cam_obj.apply(box.top_corners_obj()), obj.appearance.top_gray)

    def render_scene(self, T_world_body: Pose, objects: list[SceneObject],
                     own_boat_id: int | None = None) -> np.ndarray:
        """Scene radiance at full light, no sensor effects (uint8, output size)."""
        T_world_cam = self.camera_pose(T_world_body)
        T_cam_world = T_world_cam.inverse()
        canvas = self._background(T_world_cam.R).copy()
        fog = self.effects
        if not math.isinf(fog.fog_visibility_m):
            t_bg = fog.fog_transmission(FOG_BACKGROUND_M)
            canvas = cv2.addWeighted(canvas, t_bg, np.full_like(canvas, fog.fog_gray), 1.0 - t_bg, 0.0)
        drawable = []
        for obj in objects:
            if isinstance(obj, FlatPatch):             # on the water: under everything else
                self._fill_polygon(canvas, T_cam_world.apply(obj.corners_world), obj.gray)
                continue
            if own_boat_id is not None and obj.boat_id == own_boat_id:
                continue
            centre_world = obj.T_world_obj.apply(np.array([0.0, 0.0, -obj.box.height_m / 2.0]))
            centre_cam = T_cam_world.apply(centre_world)
            reach = 0.5 * math.sqrt(obj.box.length_m ** 2 + obj.box.width_m ** 2 + obj.box.height_m ** 2)
            if centre_cam[2] < -reach:
                continue                               # wholly behind the camera
            drawable.append((float(np.linalg.norm(centre_cam)), obj))
        drawable.sort(key=lambda item: -item[0])       # painter's order: far first
        for distance_m, obj in drawable:
            if not math.isinf(fog.fog_visibility_m):
                obj = replace(obj, appearance=fogged(obj.appearance, fog.fog_transmission(distance_m), fog.fog_gray))
            self._draw_object(canvas, T_cam_world, obj)
        if self._maps is not None:
            canvas = cv2.remap(canvas, self._maps[0], self._maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return canvas

    # ------------------------------------------------------------------ sensor

    def apply_effects(self, scene: np.ndarray, yaw_rate_radps: float = 0.0,
                      rng: np.random.Generator | None = None) -> np.ndarray:
        e = self.effects
        rng = rng if rng is not None else self._rng
        image = scene
        if e.exposure_s > 0.0 and yaw_rate_radps != 0.0:
            # image motion at the principal point of a camera turning at omega (camera
            # frame): du/dt = -fx * omega_y, dv/dt = fy * omega_x
            omega_cam = self.camera.mount.R_body_cam.T @ np.array([0.0, 0.0, yaw_rate_radps])
            intr = self.camera.intrinsics
            dx = -intr.fx_px * omega_cam[1] * e.exposure_s
            dy = intr.fy_px * omega_cam[0] * e.exposure_s
            if math.hypot(dx, dy) >= 0.25:
                image = cv2.filter2D(image, -1, _line_kernel(dx, dy), borderType=cv2.BORDER_REPLICATE)
        noisy = e.read_noise_dn > 0.0 or e.shot_noise_dn2_per_dn > 0.0
        scale = e.light_level * (1.0 + e.exposure_jitter * float(rng.standard_normal()) if e.exposure_jitter else 1.0)
        if not noisy and scale == 1.0 and e.gain == 1.0:
            return image if image is not scene else scene.copy()
        x = image.astype(np.float32)
        x *= np.float32(max(scale, 0.0))
        if noisy:
            oy = int(rng.integers(0, _NOISE_BANK_MARGIN_PX))
            ox = int(rng.integers(0, _NOISE_BANK_MARGIN_PX))
            unit = self._noise_bank[oy:oy + self.height_px, ox:ox + self.width_px]
            if e.shot_noise_dn2_per_dn > 0.0:
                sigma = cv2.sqrt(x * np.float32(e.shot_noise_dn2_per_dn) + np.float32(e.read_noise_dn ** 2))
                x += unit * sigma
            else:
                x += unit * np.float32(e.read_noise_dn)
        if e.gain != 1.0:
            x *= np.float32(e.gain)
        np.maximum(x, 0.0, out=x)
        return cv2.convertScaleAbs(x)                  # rounds and saturates at 255

    def apply_lens(self, scene: np.ndarray, T_world_body: Pose) -> np.ndarray:
        """The scene as the lens passes it to the sensor: through its smudges, with
        the sun's glare (the image itself when the lens is clean and out of the sun)."""
        e = self.effects
        image = scene
        if e.dirt_coverage > 0.0:
            if self._smudges is None or self._smudges[0] != e.dirt_coverage:
                self._smudges = (e.dirt_coverage, smudge_mask(self.width_px, self.height_px, e.dirt_coverage,
                                                              self.seed))
            image = add_smudges(image, self._smudges[1])
        if e.glare_intensity > 0.0:
            R_world_cam = self.camera_pose(T_world_body).R
            image = add_glare(image, self.camera.intrinsics.K, R_world_cam,
                              sun_direction_ned(e.sun_azimuth_deg, e.sun_elevation_deg), e.glare_intensity)
        return image

    def render(self, T_world_body: Pose, objects: list[SceneObject], yaw_rate_radps: float = 0.0,
               own_boat_id: int | None = None, rng: np.random.Generator | None = None) -> np.ndarray:
        """One camera frame (uint8 grey, height x width)."""
        scene = self.apply_lens(self.render_scene(T_world_body, objects, own_boat_id), T_world_body)
        return self.apply_effects(scene, yaw_rate_radps, rng)

    def with_effects(self, effects: CameraEffects) -> "CameraRenderer":
        return replace(self, effects=effects)
