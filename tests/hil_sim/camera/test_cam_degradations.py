"""The renderer's camera degradations, each on an image: sensor noise, low light,
sun glare and a dirty lens (hil_sim/camera/renderer.py, hil_sim/camera/lens.py)."""
import math
from dataclasses import replace

import numpy as np
import pytest

from hil_sim.camera.lens import add_glare, add_smudges, glare_veil, pixel_rays, smudge_mask, sun_direction_ned
from hil_sim.camera.renderer import MAX_GAIN, CameraEffects, CameraRenderer
from hil_sim.camera.scene import body_pose, boat_object
from hil_sim.truth import VehicleTruth
from onboard.perception.camera_model import default_camera

CAM = default_camera()
STILL = replace(CameraEffects(), exposure_jitter=0.0)


def _flat(level: int) -> np.ndarray:
    return np.full((CAM.intrinsics.height_px, CAM.intrinsics.width_px), level, np.uint8)


def test_sensor_noise_is_read_noise_plus_shot_noise_and_repeats_for_a_seed():
    renderer = CameraRenderer(CAM, replace(STILL, read_noise_dn=20.0), seed=3)
    image = renderer.apply_effects(_flat(100), rng=np.random.default_rng(5)).astype(float)
    assert image.mean() == pytest.approx(100.0, abs=0.5)
    assert image.std() == pytest.approx(math.sqrt(20.0 ** 2 + 0.03 * 100.0), rel=0.05)
    again = CameraRenderer(CAM, replace(STILL, read_noise_dn=20.0), seed=3)
    assert np.array_equal(again.apply_effects(_flat(100), rng=np.random.default_rng(5)), image.astype(np.uint8))


def test_low_light_scales_the_scene_down_and_the_gain_lifts_the_noise_more_than_the_image():
    day = CameraRenderer(CAM, STILL, seed=1).apply_effects(_flat(200), rng=np.random.default_rng(1)).astype(float)
    dusk_effects = STILL.dimmed(0.05)
    assert dusk_effects.gain == MAX_GAIN                       # 1 / 0.05 = 20 is past the gain's reach
    dusk = CameraRenderer(CAM, dusk_effects, seed=1).apply_effects(_flat(200), rng=np.random.default_rng(1))
    dusk = dusk.astype(float)
    assert dusk.mean() == pytest.approx(200 * 0.05 * MAX_GAIN, abs=1.0)       # darker: the gain ran out
    # read noise 1.5 and the shot noise of 10 grey levels, both times the gain
    assert dusk.std() == pytest.approx(MAX_GAIN * math.sqrt(1.5 ** 2 + 0.03 * 10.0), rel=0.05)
    assert dusk.mean() / dusk.std() < day.mean() / day.std() / 5
    assert STILL.dimmed(0.5).gain == 2.0


def test_the_glare_veil_falls_off_from_the_sun_and_the_sun_saturates():
    rays = pixel_rays(CAM.intrinsics.K, CAM.intrinsics.width_px, CAM.intrinsics.height_px)
    axis = np.array([0.0, 0.0, 1.0])
    veil = glare_veil(rays, axis, 2.0)
    cy, cx = CAM.intrinsics.height_px // 2, CAM.intrinsics.width_px // 2
    assert veil[cy, cx] == 255.0                               # the bloom round the sun
    # 10 deg off the sun (the veil's core): half the veil at the sun
    u10 = int(round(CAM.intrinsics.cx_px + CAM.intrinsics.fx_px * math.tan(math.radians(10.0))))
    assert veil[cy, u10] == pytest.approx(2.0 * 255 * 0.5, rel=0.03)
    assert veil[cy, cx + 10:u10].min() >= veil[cy, u10] >= veil[cy, u10:].max()
    # a sun behind the lens lights nothing
    assert not glare_veil(rays, -axis, 2.0).any()


def test_glare_on_an_image_follows_the_sun_round_the_camera():
    image = _flat(60)
    R_world_cam = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])   # looking north, level
    ahead = add_glare(image, CAM.intrinsics.K, R_world_cam, sun_direction_ned(0.0, 10.0), 3.0)
    astern = add_glare(image, CAM.intrinsics.K, R_world_cam, sun_direction_ned(180.0, 10.0), 3.0)
    assert np.array_equal(astern, image)
    v_sun = int(round(CAM.intrinsics.cy_px - CAM.intrinsics.fy_px * math.tan(math.radians(10.0))))
    assert ahead[v_sun, CAM.intrinsics.width_px // 2] == 255
    assert ahead[-1, 0] > image[-1, 0]                          # the veil reaches the far corner, weaker
    assert ahead[-1, 0] < ahead[v_sun + 60, CAM.intrinsics.width_px // 2]


def test_smudges_cover_what_was_asked_stay_put_and_take_contrast_where_they_lie():
    w, h = CAM.intrinsics.width_px, CAM.intrinsics.height_px
    mask = smudge_mask(w, h, 0.4, seed=7)
    assert mask.mean() == pytest.approx(0.4, abs=0.06)
    assert np.array_equal(mask, smudge_mask(w, h, 0.4, seed=7))
    assert not np.array_equal(mask, smudge_mask(w, h, 0.4, seed=8))
    checker = ((np.indices((h, w)).sum(axis=0) // 8) % 2 * 200 + 25).astype(np.uint8)   # 8 px squares
    seen = add_smudges(checker, mask).astype(float)
    under, clear = mask > 0.99, mask < 0.01
    assert np.abs(seen[clear] - checker[clear]).max() <= 2.0
    assert seen[under].std() < 0.2 * checker[under].std()


def test_a_dirty_lens_and_glare_reach_the_rendered_frame():
    truth = VehicleTruth(0.0, 6.0 + CAM.mount.x_m, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    scene = [boat_object(2, truth)]
    T = body_pose(0.0, 0.0, 0.0)
    ideal = CameraEffects.ideal()
    clean = CameraRenderer(CAM, ideal).render(T, scene)
    dirty = CameraRenderer(CAM, replace(ideal, dirt_coverage=1.0)).render(T, scene)
    glare = CameraRenderer(CAM, replace(ideal, glare_intensity=3.0, sun_azimuth_deg=0.0)).render(T, scene)
    assert dirty.astype(float).std() < clean.astype(float).std()
    assert glare.mean() > clean.mean() + 20
    with pytest.raises(ValueError, match="dirt_coverage"):
        CameraEffects(dirt_coverage=1.5)


def test_a_rig_renders_its_faults_conditions_and_returns_to_its_own_effects():
    from hil_sim.camera.conditions import CLEAR, CameraConditions
    from hil_sim.camera.stream import CameraRig, RigCamera, effects_under
    rig = CameraRig(1, [RigCamera(CAM)], seed=2)
    own = rig.renderers[0].effects
    rig.set_conditions(CameraConditions(noise_sigma_dn=40.0, light_level=0.25, dirt_coverage=0.3,
                                        glare_intensity=2.0, sun_azimuth_deg=45.0))
    e = rig.renderers[0].effects
    assert (e.read_noise_dn, e.light_level, e.gain, e.dirt_coverage, e.glare_intensity, e.sun_azimuth_deg) == \
        (40.0, 0.25, 4.0, 0.3, 2.0, 45.0)
    rig.set_conditions(CLEAR)
    assert rig.renderers[0].effects == own and effects_under(own, CLEAR) is own
    # a camera noisier than the fault keeps its own noise
    assert effects_under(replace(own, read_noise_dn=50.0), CameraConditions(noise_sigma_dn=20.0)).read_noise_dn == 50.0


def test_every_degradation_repeats_for_a_seed():
    truth = VehicleTruth(0.0, 5.0 + CAM.mount.x_m, 1.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    effects = replace(CameraEffects().dimmed(0.2), read_noise_dn=12.0, glare_intensity=2.0, sun_azimuth_deg=20.0,
                      dirt_coverage=0.3)
    frames = [CameraRenderer(CAM, effects, seed=4).render(body_pose(0.0, 0.0, 0.0), [boat_object(2, truth)], 0.1,
                                                          rng=np.random.default_rng(9)) for _ in range(2)]
    assert np.array_equal(*frames)
