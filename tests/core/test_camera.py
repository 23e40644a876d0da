import numpy as np
import pytest

from threeline.core.geometry.camera import Camera, Channel, Distortion
from geometry_fixtures import binned_dpa_camera


def test_linear_layout_matches_spec():
    ch = Channel("nadir", 12000, 0.0, -59.995, 0.010)
    x, y = ch.detector_xy(np.array([0, 11999, 5999.5]))
    np.testing.assert_allclose(y, [-59.995, 59.995, 0.0], atol=1e-12)
    np.testing.assert_allclose(x, 0.0)


def test_ray_in_camera_frame():
    cam = Camera("c", 80.0, (0.1, -0.2), 0.01, {"nadir": Channel("nadir", 11, 0.0, -0.05, 0.01)})
    ray = cam.ray_c("nadir", np.array([5.0]))
    np.testing.assert_allclose(ray, [[-0.1e-3, 0.2e-3, -0.08]], atol=1e-15)


@pytest.mark.parametrize("table", [False, True])
def test_detector_focal_plane_inverse_with_distortion(table):
    cam = binned_dpa_camera(table=table)
    cam.distortion = Distortion(k1=-2e-6, k2=3e-10, k3=0.0, p1=4e-6, p2=-3e-6)
    s = np.linspace(-3, 1002, 301)
    for ch in cam.channel_names:
        x, y = cam.focal_plane(ch, s)
        s2, dx = cam.detector_from_focal_plane(ch, x, y)
        assert np.max(np.abs(s2 - s)) < 1e-9
        assert np.max(np.abs(dx)) < 1e-9


def test_distortion_sign_photogrammetric():
    # k1 > 0 pushes ideal coordinates outwards relative to the measured ones
    cam = Camera("c", 80.0, (0.0, 0.0), 0.01, {"n": Channel("n", 3, 0.0, 10.0, 1.0)},
                 Distortion(k1=1e-4))
    x, y = cam.focal_plane("n", np.array([0.0]))
    assert y[0] == pytest.approx(10.0 + 10.0 * 1e-4 * 100.0)


def test_bad_detector_table_rejected():
    with pytest.raises(ValueError, match="monotonic"):
        Channel("n", 3, 0.0, 0.0, 0.01, np.array([[0, 0.0], [0, 0.02], [0, 0.01]]))


def test_unknown_channel_named():
    with pytest.raises(KeyError, match="no channel 'red'"):
        binned_dpa_camera().channel("red")
