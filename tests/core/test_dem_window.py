"""A DTM much larger than the strip (a national mosaic): the products read the window
under the strip, not the whole raster, and give what the cut DTM gives."""
from __future__ import annotations

import numpy as np
import pytest
from osgeo import gdal
from sim_fixtures import mini_mission  # noqa: F401

from threeline.core.geometry.footprint import dem_region, mission_surface
from threeline.core.geometry.terrain import Dem
from threeline.core.io.mission_io import load_mission
from threeline.core.products import ortho as O

# the mosaic reaches this many DTM pixels beyond the mission's DTM on every side: at
# the mini's 30 m pixels 6000 km, 4e10 pixels (160 GB as float32: no whole read)
PAD_PX = 100_000


@pytest.fixture(scope="module")
def national(mini_mission, tmp_path_factory):
    folder, _ = mini_mission
    dem = folder / "truth" / "dem.tif"
    ds = gdal.Open(str(dem))
    gt, nx, ny = ds.GetGeoTransform(), ds.RasterXSize, ds.RasterYSize
    bounds = (gt[0] - PAD_PX * gt[1], gt[3] + (ny + PAD_PX) * gt[5],
              gt[0] + (nx + PAD_PX) * gt[1], gt[3] - PAD_PX * gt[5])
    vrt = tmp_path_factory.mktemp("national") / "country.vrt"
    gdal.BuildVRT(str(vrt), [str(dem)], outputBounds=bounds, VRTNodata=-32768)
    assert gdal.Open(str(vrt)).RasterXSize == nx + 2 * PAD_PX
    return folder, dem, vrt


def test_the_window_under_the_mission_holds_the_dtm_s_own_heights(national):
    folder, dem, vrt = national
    m = load_mission(folder)
    region = dem_region(m, str(vrt))
    d = Dem.open(vrt, region=region)
    whole = Dem.open(dem)
    assert d.array.size < 20 * whole.array.size < 1e-3 * (whole.array.shape[0] + 2 * PAD_PX) ** 2
    # the window's pixels are the DTM's: the same heights at the same coordinates
    xs, ys = whole.node_coordinates()
    X, Y = np.meshgrid(xs[::7], ys[::7])
    np.testing.assert_array_equal(d.height_at(X, Y), whole.height_at(X, Y))
    # the mosaic read whole is refused with its size, not a MemoryError from numpy
    with pytest.raises(ValueError, match=r"DEM pixels under the area .* GB as float64.*resample the DEM"):
        Dem.open(vrt)
    surface = mission_surface(m, str(vrt))
    assert np.isfinite(surface.u_min) and surface.grid.size < 4e6


def test_an_ortho_on_a_national_dtm_is_the_ortho_on_its_cut(national, tmp_path):
    """The same ortho from the mosaic and from a cut of it 3 km beyond the mission's DTM
    (nodata where the mosaic has none, as the mosaic): the window read is the cut's."""
    folder, dem, vrt = national
    cal = str(folder / "truth" / "calibration.json")
    a, b = tmp_path / "cut.tif", tmp_path / "national.tif"
    ds = gdal.Open(str(dem))
    gt, nx, ny = ds.GetGeoTransform(), ds.RasterXSize, ds.RasterYSize
    pad = int(3000 / gt[1])
    cut = tmp_path / "cut_dtm.tif"
    gdal.Translate(str(cut), str(vrt), srcWin=[PAD_PX - pad, PAD_PX - pad, nx + 2 * pad, ny + 2 * pad])
    O.ortho(folder, a, str(cut), calibration=cal, pixel_size=6.0)
    O.ortho(folder, b, str(vrt), calibration=cal, pixel_size=6.0)
    da, db = gdal.Open(str(a)), gdal.Open(str(b))
    assert da.GetGeoTransform() == db.GetGeoTransform()
    assert (da.RasterXSize, da.RasterYSize) == (db.RasterXSize, db.RasterYSize)
    for k in (1, 2):
        np.testing.assert_array_equal(da.GetRasterBand(k).ReadAsArray(), db.GetRasterBand(k).ReadAsArray())


def test_a_geographic_dtm_window_keeps_its_margin_in_metres(mini_mission, tmp_path):
    """A DTM in degrees: the margin in longitude is widened by 1 / cos(lat), so points
    the margin reaches east and west of the region are inside the window."""
    folder, _ = mini_mission
    m = load_mission(folder)
    geo = tmp_path / "geo.tif"
    gdal.Warp(str(geo), str(folder / "truth" / "dem.tif"), dstSRS="EPSG:4326", resampleAlg="bilinear")
    whole = Dem.open(geo)
    crs = m.mission_crs()
    # a small box in the DTM's middle (mission CRS), a margin of 1000 m
    xs, ys = whole.node_coordinates()
    lat_c, lon_c = float(np.median(ys)), float(np.median(xs))
    x, y, _ = crs.geodetic_to_crs(np.radians([lat_c]), np.radians([lon_c]), np.zeros(1))
    box = np.array([[x[0] - 200, y[0] - 200], [x[0] + 200, y[0] + 200]])
    d = Dem.open(geo, region=(m.crs, box, 1000.0))
    probe = np.array([[x[0] - 1150, y[0]], [x[0] + 1150, y[0]], [x[0], y[0] - 1150], [x[0], y[0] + 1150]])
    lat, lon, _ = crs.crs_to_geodetic(probe[:, 0], probe[:, 1], np.zeros(4))
    ref = whole.height_at(np.degrees(lon), np.degrees(lat))
    assert np.all(np.isfinite(ref))
    np.testing.assert_allclose(d.height_at(np.degrees(lon), np.degrees(lat)), ref, rtol=0, atol=1e-6)
    assert d.array.size < whole.array.size


def test_an_orthometric_dtm_is_reported(mini_mission, tmp_path):
    """A DTM 47 m below the ellipsoidal heights (geoid heights, as German DGM): the ortho
    warns with the offset and the likely cause; the DTM as simulated does not."""
    from feedback import Feedback
    folder, _ = mini_mission
    src = gdal.Open(str(folder / "truth" / "dem.tif"))
    geoid = tmp_path / "dgm_dhhn.tif"
    ds = gdal.GetDriverByName("GTiff").CreateCopy(str(geoid), src)
    band = ds.GetRasterBand(1)
    a = band.ReadAsArray()
    nd = band.GetNoDataValue()
    band.WriteArray(np.where(a == nd, a, a - 47.3) if nd is not None else a - 47.3)
    ds = None
    cal = str(folder / "truth" / "calibration.json")
    fb = Feedback()
    O.ortho(folder, tmp_path / "o.tif", str(geoid), calibration=cal, pixel_size=12.0, progress=fb)
    hits = [w for w in fb.warnings if "orthometric heights" in w]
    assert len(hits) == 1 and "lie 47." in hits[0] and "below the mission's ground points" in hits[0]
    fb = Feedback()
    O.ortho(folder, tmp_path / "t.tif", str(folder / "truth" / "dem.tif"), calibration=cal, pixel_size=12.0,
            progress=fb)
    assert not [w for w in fb.warnings if "orthometric" in w]
