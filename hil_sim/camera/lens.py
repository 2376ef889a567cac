"""What the lens adds between the scene and the sensor: sun glare and a dirty lens.
Pure functions on a grey image (uint8, output size) and the camera's geometry; the
renderer applies them after the scene and before the sensor's exposure and noise,
because both are light, scattered by the optics, that the sensor then counts.

Glare. Sunlight falling on the front element scatters inside the lens and spreads
over the image as a veil whose luminance falls with the angle theta from the sun
roughly as 1 / theta^2 (Stiles-Holladay's disability glare; the scatter of camera
optics follows the same law). Here the veil is

    veil = intensity * 255 * cos_incidence * theta0^2 / (theta^2 + theta0^2)

with theta0 the glare core (GLARE_CORE_DEG: the law's 1 / theta^2 would diverge at
the sun), intensity the veil at the sun in units of full scale (the sun is some
10^5 times brighter than the scene: a veil of several times full scale near it is
an ordinary low sun in the lens), cos_incidence the cosine of the sun's angle to the optical axis (the
front element's area that the sun lights; 0 when the sun is behind the lens, where
a hood and the housing shade it). When the sun itself is in the frame its disc
saturates the pixels and the charge spills over into its neighbours (bloom): every
pixel within the bloom radius, 1 deg plus 1 deg per unit intensity, is full scale.
The veil adds to black and white alike, so it takes a tag's contrast away until the
white clips and the black follows.

Dirty lens. A smudge (grease, salt, a dried drop) on the front element scatters
what passes through it: the image behind it is blurred (SMUDGE_BLUR_PX) and a
fraction SMUDGE_SCATTER of its light is spread over a wide halo (the image
averaged over about a sixteenth of its width), which lowers its contrast. Smudges
sit still on the lens: their layout is drawn once from the camera's seed, ellipses
of random size and orientation until they cover the asked fraction of the image,
with soft edges.
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from hil_sim.camera.conditions import GLARE_CORE_DEG

BLOOM_BASE_DEG = 1.0
BLOOM_PER_INTENSITY_DEG = 1.0
SMUDGE_BLUR_PX = 5.0
SMUDGE_SCATTER = 0.6
SMUDGE_EDGE_PX = 8.0
# the veil is smooth: computed on a grid this many times coarser, then interpolated
_GLARE_GRID = 4


def sun_direction_ned(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """Unit vector towards the sun, world NED (azimuth clockwise from north)."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), -math.sin(el)])


def pixel_rays(K: np.ndarray, width_px: int, height_px: int, step: int = 1) -> np.ndarray:
    """Unit rays (camera frame, OpenCV: z along the axis) of an ideal pinhole camera
    with matrix K, through the centres of step x step blocks of pixels (step 1: every
    pixel; cv2.resize by `step` puts each block's value back on its pixels); shape
    (h, w, 3)."""
    offset = (step - 1) / 2.0
    u = np.arange(0, width_px, step, dtype=np.float32) + np.float32(offset)
    v = np.arange(0, height_px, step, dtype=np.float32) + np.float32(offset)
    x = (u[None, :] - np.float32(K[0, 2])) / np.float32(K[0, 0])
    y = (v[:, None] - np.float32(K[1, 2])) / np.float32(K[1, 1])
    x, y = np.broadcast_arrays(x, y)
    rays = np.stack([x, y, np.ones_like(x)], axis=-1)
    return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


def glare_veil(rays_cam: np.ndarray, sun_cam: np.ndarray, intensity: float) -> np.ndarray:
    """The veil's grey levels (float32, one per ray) for the sun in direction
    sun_cam (camera frame, unit) and a glare of this intensity (the veil at the
    sun, in units of full scale)."""
    cos_incidence = float(sun_cam[2])
    if intensity <= 0.0 or cos_incidence <= 0.0:
        return np.zeros(rays_cam.shape[:2], np.float32)
    cos_theta = np.clip(rays_cam @ sun_cam.astype(np.float32), -1.0, 1.0)
    theta_deg = np.degrees(np.arccos(cos_theta))
    core2 = np.float32(GLARE_CORE_DEG ** 2)
    veil = np.float32(intensity * 255.0 * cos_incidence) * core2 / (theta_deg * theta_deg + core2)
    bloom_deg = BLOOM_BASE_DEG + BLOOM_PER_INTENSITY_DEG * intensity
    veil[theta_deg < bloom_deg] = 255.0
    return veil.astype(np.float32)


def add_glare(image: np.ndarray, K: np.ndarray, R_world_cam: np.ndarray, sun_ned: np.ndarray,
              intensity: float) -> np.ndarray:
    """The image with the sun's veil and bloom added (uint8, saturating)."""
    sun_cam = R_world_cam.T @ sun_ned
    if intensity <= 0.0 or sun_cam[2] <= 0.0:
        return image
    h, w = image.shape[:2]
    coarse = glare_veil(pixel_rays(K, w, h, _GLARE_GRID), sun_cam, intensity)
    veil = cv2.resize(coarse, (coarse.shape[1] * _GLARE_GRID, coarse.shape[0] * _GLARE_GRID),
                      interpolation=cv2.INTER_LINEAR)[:h, :w]
    return cv2.convertScaleAbs(image.astype(np.float32) + veil)


def smudge_mask(width_px: int, height_px: int, coverage: float, seed: int) -> np.ndarray:
    """Where the lens is dirty (float32 in [0, 1], 1 = under a smudge), covering
    about `coverage` of the image: ellipses 5-14 % of the image width across, drawn
    from `seed` until their union covers that fraction, edges softened."""
    if coverage <= 0.0:
        return np.zeros((height_px, width_px), np.float32)
    if coverage >= 1.0:
        return np.ones((height_px, width_px), np.float32)
    rng = np.random.default_rng([seed, 2718])
    scale = 4                                  # drawn on a coarse grid: the edges are soft anyway
    w, h = max(1, width_px // scale), max(1, height_px // scale)
    mask = np.zeros((h, w), np.uint8)
    for _ in range(5000):
        if mask.mean() / 255.0 >= coverage:
            break
        a = rng.uniform(0.05, 0.14) * w
        b = a * rng.uniform(0.5, 1.0)
        centre = (int(rng.uniform(0, w)), int(rng.uniform(0, h)))
        cv2.ellipse(mask, centre, (max(1, int(a)), max(1, int(b))), rng.uniform(0, 180), 0, 360, 255, -1)
    soft = cv2.resize(mask.astype(np.float32) / 255.0, (width_px, height_px), interpolation=cv2.INTER_LINEAR)
    return cv2.GaussianBlur(soft, (0, 0), SMUDGE_EDGE_PX)


def add_smudges(image: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The image seen through smudges where `mask` says: blurred, and a fraction
    SMUDGE_SCATTER of the light spread over a wide halo."""
    x = image.astype(np.float32)
    blurred = cv2.GaussianBlur(x, (0, 0), SMUDGE_BLUR_PX)
    h, w = x.shape[:2]
    small = cv2.resize(x, (max(1, w // 16), max(1, h // 16)), interpolation=cv2.INTER_AREA)
    halo = cv2.resize(cv2.GaussianBlur(small, (0, 0), 2.0), (w, h), interpolation=cv2.INTER_LINEAR)
    seen = (1.0 - SMUDGE_SCATTER) * blurred + SMUDGE_SCATTER * halo
    out = x + mask * (seen - x)
    return cv2.convertScaleAbs(out)
