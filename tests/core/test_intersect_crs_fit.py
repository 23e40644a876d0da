"""The quadratic m -> mission CRS map of the DTM's points (core/products/intersect.m_to_crs_local)
against the exact conversion (geodetic, then the projection through OSR)."""
import numpy as np
from threeline.core.geodesy.crs import MissionCrs
from threeline.core.geodesy.local_frame import LocalFrame
from threeline.core.products import intersect as I

FRAME = LocalFrame(np.radians(34.3), np.radians(-118.2), 1000.0)


def _points(crs, centre, span, n, rng):
    """n random mission-CRS points in a box of ``span`` m (x, y) and 150 m (height), in m."""
    xyz = np.asarray(centre) + rng.uniform(-0.5, 0.5, (n, 3)) * [span, span, 150.0]
    return crs.crs_to_m(xyz)


def test_quadratic_fit_agrees_with_the_exact_map_over_a_tile():
    crs = MissionCrs("EPSG:32611", FRAME)
    rng = np.random.default_rng(5)
    # a DTM tile (250 m) and the widest spread the fit takes (LOCAL_FIT_M), far from the
    # frame's origin (a strip 30 km long): the map's third-order terms grow as d^3
    for centre, span in (((385000.0, 3796000.0, 300.0), 250.0), ((400000.0, 3820000.0, 600.0), 0.99e3)):
        X = _points(crs, centre, span, 5000, rng)
        exact = crs.m_to_crs(X)
        fit = I.m_to_crs_local(crs, X)
        assert np.max(np.abs(fit - exact)) < I.LOCAL_FIT_TOL, span
        # the fit is a fit: not the exact map's bits
        assert np.max(np.abs(fit - exact)) > 0


def test_exact_map_for_few_wide_or_geographic_points():
    rng = np.random.default_rng(6)
    utm = MissionCrs("EPSG:32611", FRAME)
    wide = _points(utm, (385000.0, 3796000.0, 300.0), 5000.0, 5000, rng)
    np.testing.assert_array_equal(I.m_to_crs_local(utm, wide), utm.m_to_crs(wide))
    few = wide[:1] + rng.uniform(-10, 10, (I.LOCAL_FIT_MIN - 1, 3))     # close, but too few for a fit
    np.testing.assert_array_equal(I.m_to_crs_local(utm, few), utm.m_to_crs(few))
    geo = MissionCrs("EPSG:4326", FRAME)
    X = _points(utm, (385000.0, 3796000.0, 300.0), 250.0, 5000, rng)
    np.testing.assert_array_equal(I.m_to_crs_local(geo, X), geo.m_to_crs(X))
