"""Mission presets of the simulator (issue 3) and the camera they fly.

Defaults follow the DPA experiment of the reference paper (Haala, Stallmann & Cramer,
section 5 and Table 1): the DPA stereo module, f = 80 mm, 2 x 6000 detectors of 10 um
(two optically butted arrays), forward/nadir/backward at +-25 deg, flown 2000 m above
ground (25 cm GSD); a 10 km x 3 km strip, about 200 signalized 1 x 1 m points, 6 of
them control.

* ``mini``: the DPA geometry with 12 detectors binned into one (1000 detectors of
  120 um: same field of view, angles and flying height, 3 m GSD), 2000 lines (6 km):
  the forward and backward views of a point are 0.93 H = 1865 m apart, so about 4 km
  of the strip is seen by all three channels. Plates of 3 GSD (9 m) so that they are
  measurable. Made in seconds (the tests' mission).
* ``dpa``: the full experiment: 12000 detectors, 10 km strip (40000 lines at 25 cm).
* ``block``: 3 strips with 30 % side overlap flown in alternating directions, a roll
  manoeuvre (+-10 deg swing) in the middle strip so that boresight and per-strip
  attitude offsets separate (docs/formats.md, section 3); binned by 4 (3000 detectors of 40 um,
  1 m GSD) and 6 km strips by default, ``binning=1`` for the full DPA resolution.

Every preset accepts any IMU grade and every option of :func:`resolve_options`.
"""
from __future__ import annotations

import copy
import os

import numpy as np

from ..errors import InputError
from ..geometry.camera import CHANNELS, Camera, Channel  # noqa: F401  (CHANNELS re-exported)

# the shipped DEM and photos (data/README.md): the plugin folder's data/, found relative
# to this file so that an installed plugin finds them wherever QGIS keeps it
DATA_DIR = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "data"))
DEFAULT_DEM = os.path.join(DATA_DIR, "dem", "bigtujunga.tif")
DEFAULT_TEXTURES = [os.path.join(DATA_DIR, "texture", f"seneca_IMG_{n}.jpg") for n in ("0447", "0450", "0452")]

DPA_FOCAL_MM = 80.0
DPA_DETECTORS = 12000
DPA_PIXEL_MM = 0.010
DPA_VIEW_DEG = 25.0

_COMMON = {
    # terrain and scene
    "dem_path": DEFAULT_DEM,
    "texture_paths": list(DEFAULT_TEXTURES),
    "crs": "EPSG:32611",
    "centre_xy": [394000.0, 3798000.0],      # mission CRS (UTM 11N), inside the DEM
    "base_height_m": 300.0,                 # mean terrain height (ellipsoidal) after placement
    "relief_scale": 0.5,                    # SRTM relief scaled to rolling hills (+-300 m)
    "surface_spacing_m": None,              # truth surface grid (None: the DEM's, 30 m)
    "texture_resolution_gsd": 0.5,          # photo pixel on the ground, in GSD
    "texture_rotation_deg": 30.0,
    "texture_contrast": 0.8,
    "sun_azimuth_deg": 135.0, "sun_elevation_deg": 45.0, "ambient": 0.5,
    # camera
    "binning": 1,
    "butting_offset_um": (3.0, 2.0),        # along, across shift of the second array half
    # flight
    "height_above_terrain_m": 2000.0,
    "speed_m_s": 70.0,
    "heading_deg": 90.0,
    "n_strips": 1,
    "side_overlap": 0.3,
    "alternate_directions": True,
    "strip_length_m": None,                 # None: n_lines * GSD
    "n_lines": 2000,
    "turbulence": {},                       # Turbulence fields overriding the defaults
    "roll_manoeuvre_deg": None,             # peak roll of a swing in the middle of strip 2 (or 1)
    "lead_s": 20.0,
    "lead_turn_deg": 180.0,                 # procedure turn onto/off every line (heading observability)
    "turn_bank_deg": 25.0,
    "run_in_s": 20.0,                       # straight flight between the turn and the imaged part
    "t0": 302400.0,
    "truth_rate_hz": 200.0,
    # system calibration truth
    "boresight_deg": None,                  # None: drawn per seed, each |angle| in 0.1..0.5 deg
    "lever_arm_camera_m": [0.12, -0.05, 0.18],
    "lever_arm_gps_m": [0.30, -0.10, -1.50],
    "lever_arm_survey_sigma_m": 0.01,       # a priori (strip.json) = truth + N(0, sigma)
    # GPS / IMU
    "imu_grade": "navigation",
    "imu_rate_hz": 200.0,
    "gps_rate_hz": 2.0,
    # the GPS vectors all in east, north, up (docs/conventions.md): 1-sigma noise in the
    # local level frame, offset (m) and drift (m/s) in the m frame
    "gps_noise_m": [0.02, 0.02, 0.04],
    "gps_offset_m": [0.0, 0.0, 0.0],
    "gps_drift_m_s": [0.0, 0.0, 0.0],
    "gps_outages": [],
    "store_trajectory": True,               # write strips/<s>/trajectory.csv (external solution)
    "ins_offset_sigma_deg": [0.01, 0.01, 0.03],     # its attitude errors (paper eq. 2)
    "ins_drift_sigma_deg_s": [1e-5, 1e-5, 3e-5],
    # ground points
    "n_points": 200,
    "n_control": 6,
    "plate_size_m": None,                   # None: max(1 m, 3 GSD)
    "control_sigma_m": [0.02, 0.02, 0.03],
    "check_sigma_m": [0.02, 0.02, 0.03],
    "measurement_sigma_px": 0.3,
    "point_margin_m": 150.0,
    # rendering
    "n_sub": 2, "psf_sigma_px": 0.5, "dark_dn": 8.0, "gain_dn": 240.0, "e_per_dn": 40.0,
    "read_noise_e": 25.0, "block_lines": None, "compress": "DEFLATE", "threads": 2,
    "ortho_pixel_m": None,                  # None: GSD (>= 0.5 m)
    "render_images": True,                  # False: blank sparse images of the right size, coarse ortho
    "dem_pixel_m": 10.0,
}

PRESETS = {
    "mini": {"binning": 12, "n_lines": 2000},
    "dpa": {"binning": 1, "n_lines": 40000},
    "block": {"binning": 4, "n_lines": 6000, "n_strips": 3, "roll_manoeuvre_deg": 10.0},
}


def resolve_options(preset, **options) -> dict:
    """Every parameter of a mission: the common defaults, the preset's, then ``options``
    (unknown names are errors). Derived values (gsd_m, detectors, pixel_mm, dt_line_s,
    plate_size_m, ...) are added."""
    if preset not in PRESETS:
        raise InputError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    cfg = copy.deepcopy(_COMMON)
    cfg.update(copy.deepcopy(PRESETS[preset]))
    unknown = sorted(set(options) - set(cfg))
    if unknown:
        raise InputError(f"unknown simulator option(s): {', '.join(unknown)}")
    cfg.update({k: v for k, v in options.items() if v is not None})
    cfg["preset"] = preset
    _place_on_user_dem(cfg, options)
    cfg["texture_paths"] = _texture_paths(cfg["texture_paths"])
    b = int(cfg["binning"])
    if b < 1 or DPA_DETECTORS % b:
        raise InputError(f"binning must divide {DPA_DETECTORS}, got {b}")
    cfg["detectors"] = DPA_DETECTORS // b
    cfg["pixel_mm"] = DPA_PIXEL_MM * b
    cfg["focal_length_mm"] = DPA_FOCAL_MM
    cfg["view_angle_deg"] = DPA_VIEW_DEG
    gsd = cfg["height_above_terrain_m"] * cfg["pixel_mm"] / DPA_FOCAL_MM
    cfg["gsd_m"] = gsd
    cfg["dt_line_s"] = gsd / cfg["speed_m_s"]
    if cfg["strip_length_m"] is not None:
        cfg["n_lines"] = int(round(cfg["strip_length_m"] / gsd))
    cfg["n_lines"] = int(cfg["n_lines"])
    if cfg["n_lines"] < 10:
        raise InputError(f"a strip needs at least 10 lines, got {cfg['n_lines']}")
    cfg["strip_length_m"] = cfg["n_lines"] * gsd
    cfg["swath_m"] = cfg["detectors"] * cfg["pixel_mm"] / DPA_FOCAL_MM * cfg["height_above_terrain_m"]
    if cfg["plate_size_m"] is None:
        cfg["plate_size_m"] = max(1.0, 3.0 * gsd)
    if cfg["ortho_pixel_m"] is None:
        cfg["ortho_pixel_m"] = max(gsd, 0.5)
    if cfg["block_lines"] is None:
        cfg["block_lines"] = int(max(16, min(256, 1_500_000 // cfg["detectors"])))
    cfg["n_strips"] = int(cfg["n_strips"])
    if cfg["n_strips"] < 1:
        raise InputError("n_strips must be at least 1")
    if int(cfg["n_control"]) < 0 or int(cfg["n_control"]) > int(cfg["n_points"]):
        raise InputError("n_control must be between 0 and n_points")
    from ..ins.imu_models import IMU_GRADES
    if cfg["imu_grade"] not in IMU_GRADES:
        raise InputError(f"unknown IMU grade {cfg['imu_grade']!r}; choose one of {', '.join(IMU_GRADES)}")
    return cfg


def _place_on_user_dem(cfg, options):
    """A DEM of the user's own (``dem_path`` other than the shipped one) brings its own
    CRS and place: unless ``crs``/``centre_xy`` are given, the mission CRS is the DEM's
    and the strips are centred on it (:func:`.scene.dem_placement`)."""
    dem = options.get("dem_path")
    if not dem or os.path.abspath(os.fspath(dem)) == os.path.abspath(DEFAULT_DEM):
        return
    from .scene import dem_placement
    crs, centre = dem_placement(dem)
    cfg["dem_path"] = os.path.abspath(os.fspath(dem))
    if options.get("crs") is None:
        cfg["crs"] = crs
    if options.get("centre_xy") is None:
        cfg["centre_xy"] = centre


def _texture_paths(paths):
    """The photo files of the ground texture as absolute paths (one path or a list);
    each must exist (read by :class:`.texture.TextureMosaic`)."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    paths = [os.path.abspath(os.fspath(p)) for p in paths]
    if not paths:
        raise InputError("texture: at least one photo is needed")
    for p in paths:
        if not os.path.isfile(p):
            raise InputError(f"texture photo {p}: no such file")
    return paths


def dpa_camera(binning=1, butting_offset_um=(3.0, 2.0), name=None) -> Camera:
    """The DPA stereo module (f = 80 mm, x = +-f tan 25 deg), detectors binned by
    ``binning``. Each channel is two butted arrays: the second half's detectors are
    shifted by ``butting_offset_um`` (along track, across track) against the first's,
    given as a detector table (documented camera.json ``detector_table``)."""
    n = DPA_DETECTORS // binning
    pix = DPA_PIXEL_MM * binning
    x_off = DPA_FOCAL_MM * np.tan(np.radians(DPA_VIEW_DEG))
    y_first = -(n - 1) / 2 * pix
    s = np.arange(n)
    second = s >= n // 2
    dx, dy = (1e-3 * v for v in butting_offset_um)
    chans = {}
    for ch, x in zip(CHANNELS, (x_off, 0.0, -x_off)):
        table = np.column_stack([x + np.where(second, dx, 0.0), y_first + s * pix + np.where(second, dy, 0.0)])
        if not any(butting_offset_um):
            table = None
        chans[ch] = Channel(ch, n, x, y_first, pix, table)
    label = name or ("DPA stereo module" + (f" (detectors binned by {binning})" if binning > 1 else ""))
    return Camera(label, DPA_FOCAL_MM, (0.0, 0.0), pix, chans)
