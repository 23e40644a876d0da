"""Matching primitives on synthetic data with exactly known geometry: band-limited
crops of the real NIR texture, warped analytically (tests/core/matching_synth.py)."""
import numpy as np
import pytest

from threeline.core.matching.interest_points import estimate_noise, grid_interest_points
from threeline.core.matching.lsm import lsm
from threeline.core.matching.ncc import ncc_match
from threeline.core.matching.patches import bicubic, extract_patches, warp_window
from threeline.core.matching.targets import TargetSettings, centroid_plate, plate_template

from matching_synth import BandLimited, load_texture, warped_pair


@pytest.fixture(scope="module")
def texture():
    return load_texture()


def test_bicubic_reproduces_quadratics_and_derivatives():
    r, c = np.mgrid[0:40, 0:50].astype(float)

    def f(r, c):
        return 3.0 + 0.5 * r - 0.25 * c + 0.02 * r * r + 0.01 * r * c - 0.03 * c * c

    img = f(r, c)
    rng = np.random.default_rng(3)
    rr, cc = rng.uniform(2, 37, 200), rng.uniform(2, 47, 200)
    v, vr, vc = bicubic(img, rr, cc, derivatives=True)
    np.testing.assert_allclose(v, f(rr, cc), atol=1e-9)
    np.testing.assert_allclose(vr, 0.5 + 0.04 * rr + 0.01 * cc, atol=1e-9)
    np.testing.assert_allclose(vc, -0.25 + 0.01 * rr - 0.06 * cc, atol=1e-9)
    assert np.isnan(bicubic(img, [-0.5], [3.0])[0])


def test_warp_window_geometry_on_a_ramp():
    r, c = np.mgrid[0:200, 0:200].astype(np.float32)
    img = (2.0 * r + 0.5 * c).astype(np.float32)
    A = np.array([[1.1, 0.2], [-0.15, 0.9]])
    centre = np.array([100.3, 97.6])
    w = warp_window(img, centre, A, 8)
    o = np.arange(-8, 9)
    dl, ds = np.meshgrid(o, o, indexing="ij")
    tl = centre[0] + A[0, 0] * dl + A[0, 1] * ds
    ts = centre[1] + A[1, 0] * dl + A[1, 1] * ds
    np.testing.assert_allclose(w, 2.0 * tl + 0.5 * ts, atol=0.2)  # cv2 float32 + 1/32 px map grid
    p = extract_patches(img, centre[None], A[None], 8)[0]
    np.testing.assert_allclose(p, 2.0 * tl + 0.5 * ts, atol=1e-4)
    assert warp_window(img, (3.0, 100.0), A, 8) is None


def _ncc_lsm(ref, tgt, half=10, search=8, affine0=np.eye(2)):
    c = ref.shape[0] // 2
    T = ref[c - half:c + half + 1, c - half:c + half + 1]
    win = warp_window(tgt.astype(np.float32), (c, c), affine0, half + search)
    r = ncc_match(T, win)
    start = np.array([c, c]) + affine0 @ r.offset
    return r, lsm(T[None], tgt, start[None], affine0[None])


@pytest.mark.parametrize("noise,limit", [(0.0, 0.05), (2.0, 0.12)])
def test_ncc_lsm_recover_affine_shift(texture, noise, limit):
    rng = np.random.default_rng(7 if noise else 8)
    errs, sig = [], []
    for _ in range(12):
        A = np.array([[1.0, 0.0], [0.0, 1.0]]) + rng.uniform(-0.06, 0.06, (2, 2))
        shift = rng.uniform(-4, 4, 2)
        ref, tgt, truth = warped_pair(rng, tile_size=72, half=24, affine=A, shift=shift, noise=noise,
                                      texture=texture, gain=1.1, offset=-7.0)
        r, res = _ncc_lsm(ref, tgt)
        assert r.peak > 0.5 and res.ok[0]
        errs.append(res.position[0] - truth["target_centre"])
        sig.append(res.sigma[0])
        np.testing.assert_allclose(res.affine[0], A, atol=0.05 + 0.02 * noise)
        np.testing.assert_allclose(res.radiometry[0], [7.0 / 1.1, 1 / 1.1], rtol=0.2, atol=2.0)
    rms = np.sqrt(np.mean(np.square(errs)))
    assert rms < limit, rms
    if noise:
        # the LSM precision estimate has the right order of magnitude
        assert 0.25 < np.mean(sig) / rms < 4.0


def test_ncc_flags_repetitive_texture_as_ambiguous(texture):
    r, c = np.mgrid[0:80, 0:80].astype(float)
    stripes = 100 + 40 * np.sin(2 * np.pi * c / 7.0) + 0 * r
    T = stripes[30:51, 30:51]
    res = ncc_match(T, stripes[20:61, 20:61].astype(np.float32))
    assert res.ratio > 0.95
    rng = np.random.default_rng(1)
    ref, tgt, truth = warped_pair(rng, tile_size=72, half=24, shift=(2.0, -3.0), texture=texture)
    res = ncc_match(ref[14:35, 14:35], tgt[6:43, 6:43].astype(np.float32))
    np.testing.assert_allclose(res.offset, [2.0, -3.0], atol=0.3)
    assert res.ratio < 0.85


def test_forstner_points_repeatable_and_cover_the_grid(texture):
    tile = texture[500:756, 500:756]
    bl = BandLimited(tile, 0.8)
    o = np.arange(256.0)
    L, S = np.meshgrid(o, o, indexing="ij")
    rng = np.random.default_rng(2)
    a = bl.sample(L, S) + rng.normal(0, 1.0, L.shape)
    shift = np.array([0.3, -0.45])
    b = bl.sample(L + shift[0], S + shift[1]) + rng.normal(0, 1.0, L.shape)
    b[:, 200:] = b[:, 200:].mean()              # a featureless field
    ia = grid_interest_points(a, cell=32, margin=8)
    ib = grid_interest_points(b, cell=32, margin=8)
    # every textured cell gets its point, the featureless cells none
    assert np.all(ia.cell_w > 0)
    assert np.all(ib.cell_w[:, 7] == 0) and np.all(ib.cell_w[:, :6] > 0)
    assert np.all(ib.position[:, 1] < 200 + 3)
    # the same features are found again after the sub-pixel shift
    from scipy.spatial import cKDTree
    sel = ia.position[:, 1] < 190
    d, _ = cKDTree(ib.position).query(ia.position[sel] - shift)
    assert np.mean(d < 0.5) > 0.75, np.mean(d < 0.5)
    assert np.sqrt(np.mean(d[d < 0.5] ** 2)) < 0.3
    assert abs(estimate_noise(rng.normal(50, 2.0, (200, 200))) - 2.0) < 0.1


def _render_plate(rng, texture, J, centre, size_m, psf, noise, n=61, sub=16):
    """Plate on texture, rendered independently of `plate_template`: supersampled
    footprint on a fine grid, PSF blur on the fine grid, then area average."""
    import cv2
    r0, c0 = rng.integers(0, texture.shape[0] - n), rng.integers(0, texture.shape[1] - n)
    bg = texture[r0:r0 + n, c0:c0 + n].astype(np.float32)
    bg = cv2.GaussianBlur(bg, (0, 0), 0.8)
    fine = (np.arange(n * sub) + 0.5) / sub - 0.5
    L, S = np.meshgrid(fine - centre[0], fine - centre[1], indexing="ij")
    Ji = np.linalg.inv(J)
    e, nn = Ji[0, 0] * L + Ji[0, 1] * S, Ji[1, 0] * L + Ji[1, 1] * S
    plate = ((np.abs(e) <= size_m / 2) & (np.abs(nn) <= size_m / 2)).astype(np.float32)
    plate = cv2.GaussianBlur(plate, (0, 0), psf * sub)
    cover = plate.reshape(n, sub, n, sub).mean(axis=(1, 3))
    bgr = cv2.resize(bg, (n, n))
    img = bgr * (1 - cover) + 245.0 * cover + rng.normal(0, noise, (n, n))
    return np.clip(np.round(img), 0, 255)


def test_plate_centroid_subpixel_on_texture(texture):
    rng = np.random.default_rng(11)
    st = TargetSettings(plate_size_m=1.0, psf_sigma_px=0.7)
    errs, found = [], 0
    for k in range(20):
        gsd = rng.uniform(0.2, 0.3)
        J = np.array([[0.0, -1.0], [1.0, 0.0]]) / gsd + rng.uniform(-0.4, 0.4, (2, 2))
        centre = 30 + rng.uniform(-0.5, 0.5, 2)
        img = _render_plate(rng, texture, J, centre, 1.0, 0.7, 1.5)
        pred = centre + rng.uniform(-4, 4, 2)
        pos, sig, ok, info = centroid_plate(img, pred, J, 6.0, st)
        found += ok
        if ok:
            errs.append(pos - centre)
    assert found == 20
    assert np.sqrt(np.mean(np.square(errs))) < 0.1


def test_plate_template_is_centred():
    J = np.array([[0.3, -4.0], [4.2, 0.5]])
    t = plate_template(J, 1.0, 8, 0.6, offset=(0.25, -0.4))
    o = np.arange(17) - 8
    w = t / t.sum()
    assert abs(w.sum(axis=1) @ o - 0.25) < 0.02 and abs(w.sum(axis=0) @ o + 0.4) < 0.02
    assert abs(t.sum() - abs(np.linalg.det(J))) < 0.05 * abs(np.linalg.det(J))


def test_banded_interest_points_equal_whole_image():
    import cv2
    rng = np.random.default_rng(1)
    img = cv2.GaussianBlur(rng.normal(100, 30, (1500, 700)).astype(np.float32), (0, 0), 2.0)
    img = np.clip(img + rng.normal(0, 1, img.shape), 0, 255).astype(np.uint8)
    whole = grid_interest_points(img, cell=64, margin=13, band_lines=100000)
    bands = grid_interest_points(img, cell=64, margin=13, band_lines=130)     # 2 cells + halo per band
    assert len(whole) > 200 and len(whole) == len(bands)
    a, b = np.lexsort(whole.pixel.T[::-1]), np.lexsort(bands.pixel.T[::-1])
    np.testing.assert_array_equal(whole.pixel[a], bands.pixel[b])
    np.testing.assert_allclose(whole.position[a], bands.position[b], atol=1e-9)
    np.testing.assert_array_equal(whole.cell_w, bands.cell_w)
    assert whole.w_min == bands.w_min


def test_consistent_target_offsets_reject_the_far_detection():
    from threeline.core.matching.targets import consistent_offsets
    rng = np.random.default_rng(3)
    pred = np.column_stack([np.sort(rng.uniform(0, 8000, 30)), rng.uniform(0, 12000, 30)])
    drift = np.column_stack([2.0 + pred[:, 0] / 4000.0, -1.0 + 0.0 * pred[:, 0]])   # smooth model error
    det = pred + drift + rng.normal(0, 0.2, pred.shape)
    det[7] += [0.0, 70.0]                     # a bright roof inside the search window
    det[20] += [5.0, 0.0]
    ok = consistent_offsets(pred, det)
    assert not ok[7] and not ok[20] and ok.sum() == 28
    assert consistent_offsets(pred[:3], det[:3]).all()          # too few to judge


def test_masked_ncc_finds_a_thin_streak_in_texture_and_padded_crop():
    import cv2
    from threeline.core.matching.patches import crop_padded
    rng = np.random.default_rng(5)
    win = cv2.GaussianBlur(rng.normal(120, 40, (41, 41)).astype(np.float32), (0, 0), 1.0)
    tmpl = np.zeros((21, 21), np.float32)
    cv2.line(tmpl, (3, 12), (17, 8), 1.0, 1)                 # a plate sheared into a streak
    win[4 + 3:4 + 18, 6:27] = np.where(tmpl[3:18] > 0, 250.0, win[4 + 3:4 + 18, 6:27])   # at offset (-6, -4)
    mask = cv2.dilate((tmpl > 0.1).astype(np.uint8), np.ones((3, 3), np.uint8))
    r = ncc_match(tmpl, win, mask=mask)
    assert r.peak > 0.6 and np.allclose(r.offset, [-6.0, -4.0], atol=0.5)
    img = np.arange(100, dtype=np.float32).reshape(10, 10)
    w = crop_padded(img, (1, 8), 3)
    assert w.shape == (7, 7) and w[2, 2] == img[0, 7] and np.all(w[:2] == np.median(img[0:5, 5:10]))
    assert crop_padded(img, (-1, 5), 3) is None


def test_remap_and_warp_work_on_strips_longer_than_opencv_limit():
    """A DPA strip has 40000 lines; OpenCV's remap / warpAffine take at most 32767."""
    from threeline.core.matching.matcher import _remap
    rng = np.random.default_rng(2)
    img = rng.integers(0, 255, (40000, 40)).astype(np.uint8)
    rows, cols = np.meshgrid(np.arange(39000.3, 39010.3), np.arange(10.6, 20.6), indexing="ij")
    import cv2
    a = _remap(img, rows, cols)
    b = cv2.remap(img[38990:39020], cols.astype(np.float32), (rows - 38990).astype(np.float32), cv2.INTER_CUBIC)
    np.testing.assert_allclose(a, b, atol=1e-4)
    w = warp_window(img, (39005.0, 20.0), np.eye(2), 5)
    np.testing.assert_allclose(w, img[39000:39011, 15:26].astype(np.float32), atol=1e-3)


@pytest.mark.parametrize("direction", [(1.0, 0.0), (0.8, 0.6)])
def test_lsm_curvature_terms_remove_the_bias_of_a_curved_displacement(texture, direction):
    """A target displaced along e by a field curved over the window (the parallax of
    relief the prediction surface misses): the affine fit is biased at the centre by
    the mean of the curvature, the fit with the three curvature terms is not."""
    from threeline.core.matching.lsm import lsm_mapped
    from threeline.core.matching.patches import patch_grid
    e = np.asarray(direction, float)
    h = 10
    dl, ds = patch_grid(h)
    errs = {False: [], True: []}
    rng = np.random.default_rng(4)
    for _ in range(6):
        r0, c0 = rng.integers(0, texture.shape[0] - 96, 2)
        bl = BandLimited(texture[r0:r0 + 96, c0:c0 + 96], 0.8)
        image = bl.grid()
        c = np.array([48.0, 48.0])
        k = (0.12 * dl * dl + 0.05 * dl * ds - 0.08 * ds * ds) / h       # px along e, 1.2 px at the edge
        # the template shows the target at c + x + e k(x): exact samples of the band-limited image
        T = bl.sample(c[0] + dl + e[0] * k, c[1] + ds + e[1] * k)
        for curved in (False, True):
            res = lsm_mapped(T[None], image, (c[0] + dl)[None], (c[1] + ds)[None], affine=True,
                             curvature=e[None] if curved else None)
            assert res.ok[0]
            if curved:                   # the matcher keeps the terms only where significant
                assert res.curvature_chi2[0] > 7.81
            errs[curved].append(res.position[0] - c)
    affine = np.sqrt(np.mean(np.sum(np.square(errs[False]), axis=1)))
    curved = np.sqrt(np.mean(np.sum(np.square(errs[True]), axis=1)))
    assert affine > 0.15, affine            # 0.19-0.21 px
    assert curved < 0.02, curved            # 0.002-0.007 px


def test_restart_returns_a_true_match_and_leaves_a_displaced_one(texture):
    """consistency.restart: the matching started again at the true position comes back
    to it within a few hundredths of a pixel; started at a position 0.3 px off (a
    biased LSM solution), it lands 0.3 px away and fails the 0.1 px test."""
    from threeline.core.matching.consistency import restart
    from threeline.core.matching.matcher import MatchSettings
    bl = BandLimited(texture[:160, :160], 0.8)
    ref = bl.grid().astype(np.float32)
    shift = np.array([2.37, -1.61])
    rr, cc = np.mgrid[0:160, 0:160].astype(float)
    tgt = bl.sample(rr + shift[0], cc + shift[1]).astype(np.float32)     # tgt(x - shift) = ref(x)

    def cmap(lines, samples):                                           # a prediction 0.8 px off
        return np.asarray(lines, float) - shift[0] + 0.8, np.asarray(samples, float) - shift[1]

    pix = np.array([[40, 40], [40, 110], [110, 60], [80, 80], [115, 115]])
    truth = pix - shift
    ok, d = restart(ref, pix, tgt, truth, cmap, MatchSettings(), tol=0.1)
    assert ok.all() and np.nanmax(d) < 0.03, d
    off = truth + np.array([0.3, 0.0])
    ok, d = restart(ref, pix, tgt, off, cmap, MatchSettings(), tol=0.1)
    assert not ok.any()
    np.testing.assert_allclose(d, 0.3, atol=0.03)
    ok, d = restart(ref, pix, tgt, np.full((5, 2), np.nan), cmap, MatchSettings())
    assert not ok.any() and np.isnan(d).all()
