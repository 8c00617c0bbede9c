"""The repose angle from photos: synthetic heaps of known angle (noise, uneven lighting, a
textured background, a slight camera roll) recovered within 0.5 degree; rendered piles
measured by the photo method agree with the slab method; every bad input."""

import imageio.v3 as iio
import numpy as np
import pytest
from skimage.util import img_as_ubyte

from demcal.experiments.angle import repose_angle
from demcal.imaging import PhotoError, diagnostic_figure, measure_repose_photo
from demcal.imaging.render import image_repose_angle, render_silhouette
from tests.experiments.test_angle import cone
from tests.imaging.synthetic import heap_photo


@pytest.mark.parametrize("angle", [18.0, 25.0, 32.0, 40.0])
@pytest.mark.parametrize("seed", [0, 1])
def test_synthetic_heaps_within_half_a_degree(angle, seed):
    # rolled 1.5 degrees, corrected from the plate's edge; strong lighting gradient, noise
    image, edge = heap_photo(angle, seed=seed, roll_deg=1.5 - 3.0 * seed, noise=0.08,
                             gradient=0.5)
    r = measure_repose_photo(image, horizontal=edge)
    assert r.left_deg == pytest.approx(angle, abs=0.5)
    assert r.right_deg == pytest.approx(angle, abs=0.5)
    assert r.roll_deg == pytest.approx(-(1.5 - 3.0 * seed), abs=0.01)


def test_an_uneven_heap_and_a_light_pile_on_a_dark_background():
    image, _ = heap_photo(22.0, right_deg=34.0, seed=3, dark=False, rgb=False)
    r = measure_repose_photo(image)
    assert (r.left_deg, r.right_deg) == (pytest.approx(22.0, abs=0.5),
                                         pytest.approx(34.0, abs=0.5))
    assert r.angle_deg == pytest.approx(28.0, abs=0.5)


def test_a_rolled_camera_without_the_reference_tilts_the_flanks():
    """The roll correction is needed: without it each flank is off by about the roll."""
    image, edge = heap_photo(30.0, seed=4, roll_deg=3.0)
    raw = measure_repose_photo(image)
    assert abs(raw.left_deg - 30.0) > 2.0 and abs(raw.right_deg - 30.0) > 2.0
    fixed = measure_repose_photo(image, horizontal=edge)
    assert abs(fixed.left_deg - 30.0) < 0.5 and abs(fixed.right_deg - 30.0) < 0.5


def test_a_horizon_given_right_to_left_is_the_same_and_a_steep_one_is_refused():
    """The edge's two points in either order are one line: the same roll, the same angles
    (before, right to left turned the photo upside down); a line 30 degrees off level is
    not a plate's edge."""
    image, edge = heap_photo(30.0, seed=4, roll_deg=3.0)
    forward = measure_repose_photo(image, horizontal=edge)
    backward = measure_repose_photo(image, horizontal=edge[::-1])
    assert backward.roll_deg == pytest.approx(forward.roll_deg, abs=1e-9)
    assert (backward.left_deg, backward.right_deg) == (pytest.approx(forward.left_deg),
                                                       pytest.approx(forward.right_deg))
    steep = ((0.0, 0.0), (100.0, 100.0 * np.tan(np.radians(30.0))))
    with pytest.raises(PhotoError, match=r"30\.0 degrees off level"):
        measure_repose_photo(image, horizontal=steep)


def test_a_photo_file_and_its_diagnostic_figure(tmp_path):
    image, _ = heap_photo(27.0, seed=5)
    path = tmp_path / "front.jpg"
    iio.imwrite(path, img_as_ubyte(image), quality=85)
    r = measure_repose_photo(path, mm_per_px=0.2)
    assert r.angle_deg == pytest.approx(27.0, abs=0.5)
    assert r.height_mm == pytest.approx(0.2 * r.height_px)
    fig = diagnostic_figure(path, r, "front")
    out = tmp_path / "diag.png"
    fig.savefig(out)
    assert out.stat().st_size > 20_000


@pytest.mark.parametrize("angle", [25.0, 30.0])
def test_rendered_piles_agree_with_the_slab_method(angle):
    """Rough sphere cones 10-13 diameters high, rendered as silhouettes seen along y and x and
    measured as photos: within 1 degree of the slab method on the same pile, and of the
    cone. (Lower piles read lower by the photo method: docs/validation.md.)"""
    pos, rad = cone(angle, base=0.16, seed=1)
    slab = repose_angle(pos, rad)
    image = image_repose_angle(pos, rad)
    assert image["angle_deg"] == pytest.approx(slab.mean, abs=1.0)
    assert image["angle_deg"] == pytest.approx(angle, abs=1.0)
    assert set(image["by_view_deg"]) == {"y", "x"}
    silhouette = render_silhouette(pos, rad, "x")
    assert silhouette.min() == pytest.approx(0.1) and silhouette.max() == pytest.approx(0.9)


def test_bad_photos_are_clear_errors(tmp_path):
    text = tmp_path / "notes.jpg"
    text.write_text("not a photo")
    with pytest.raises(PhotoError, match="not an image"):
        measure_repose_photo(text)
    with pytest.raises(PhotoError, match=r"missing\.png: file not found"):
        measure_repose_photo(tmp_path / "missing.png")
    with pytest.raises(PhotoError, match="uniform"):
        measure_repose_photo(np.full((200, 300), 0.5))
    speckle = np.full((200, 300), 0.9)
    speckle[100:102, 100:102] = 0.1  # a few dark pixels: no pile
    with pytest.raises(PhotoError, match="no pile found"):
        measure_repose_photo(speckle)
    box = np.full((200, 300), 0.9)
    box[150:190, 20:280] = 0.1  # a flat slab: its flanks are vertical edges, too short
    with pytest.raises(PhotoError, match="flank too short"):
        measure_repose_photo(box, min_points=200)
    image, _ = heap_photo(25.0)
    with pytest.raises(PhotoError, match="band"):
        measure_repose_photo(image, band=(0.8, 0.2))
    with pytest.raises(PhotoError, match="threshold"):
        measure_repose_photo(image, threshold=2.0)
    with pytest.raises(PhotoError, match="pile = 'grey'"):
        measure_repose_photo(image, pile="grey")
    with pytest.raises(PhotoError, match="shape"):
        measure_repose_photo(np.zeros(50))


def test_the_repose_test_reports_both_methods_and_a_campaign_can_calibrate_on_photos():
    from demcal.calibration import CampaignConfig
    from demcal.experiments import ContactParameters, CylinderLiftReposeTest

    config = CampaignConfig(particle={"angle_method": "photo"})
    assert config.experiment_config("repose")["image_method"] is True
    assert "image_method" not in CampaignConfig().experiment_config("repose")
    test = CylinderLiftReposeTest(cylinder_height_mm=40.0, lift_speed_m_s=0.05,
                                  image_method=True)
    run = test.run(ContactParameters(rolling_friction=0.2), seed=1)
    values = run.values
    # the photo is of the pile the slab method measured: the whole settled pile
    photo = image_repose_angle(run.arrays["position"], run.arrays["radius"])
    assert values["repose_angle_image_deg"] == photo["angle_deg"]
    assert values["repose_angle_image_by_view_deg"] == photo["by_view_deg"]
    assert len(run.arrays["radius"]) == values["n_on_plate"]
    flanks = [a for pair in values["repose_angle_image_by_view_deg"].values() for a in pair]
    assert values["repose_angle_image_deg"] == pytest.approx(np.mean(flanks))
    # a pile 4 diameters high: the photo's flank line runs through the rounded top and the
    # toe, so it reads lower than the slab method (docs/validation.md; 13 vs 26 deg here),
    # which the method's own check on taller cones above does not show
    assert values["repose_angle_image_deg"] < values["repose_angle_deg"] - 5.0
