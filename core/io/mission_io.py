"""mission.json (docs/formats.md, section 5): load a whole mission, write one (simulator, tests).

``load_mission(path)`` accepts mission.json or a folder holding it. Relative paths are
relative to the file that names them. The camera of a strip is its strip.json's
``camera`` if given, else the mission's. ``origin`` (docs/formats.md, section 1) is (lat, lon, h)
in rad, rad, m: the file's (degrees) or, when absent, the mean antenna position of
all strips' GPS records (the trajectory's for strips without GPS).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..geometry.line_times import LineTimes
from .camera_io import read_camera, write_camera
from .errors import MissionFileError
from .gps_io import GpsRecord, read_gps, write_gps
from .ground_points_io import GroundPoints, read_ground_points, write_ground_points
from .image_io import image_size, write_image
from .imu_io import ImuRecord, read_imu, write_imu
from .jsonfile import check_format, get, read_json, resolve, write_json
from .measurements_io import Measurements, read_measurements, write_measurements
from .strip_io import StripDefinition, read_strip, write_strip
from .trajectory_io import read_trajectory, write_trajectory

FORMAT = "threeline-mission/1"
MISSION_FILE = "mission.json"
_KNOWN = {"format", "crs", "origin", "camera", "strips", "ground_points", "measurements"}


def find_mission_json(path) -> str:
    """Absolute path of mission.json from a file path or a folder that holds it."""
    path = os.path.abspath(os.fspath(path))
    if os.path.isdir(path):
        cand = os.path.join(path, MISSION_FILE)
        if not os.path.isfile(cand):
            raise MissionFileError(path, f"folder has no {MISSION_FILE}")
        return cand
    if not os.path.exists(path):
        raise MissionFileError(path, "mission file not found")
    return path


class Mission:
    """A loaded mission. Attributes: ``path`` (mission.json), ``folder``, ``crs`` (text),
    ``camera`` (the mission's Camera, or the first strip's when the mission names none),
    ``camera_path``, ``strips`` (list of StripDefinition, each with ``.camera``),
    ``ground_points`` (GroundPoints, empty if none), ``ground_points_path``,
    ``measurements`` (all files concatenated; ``files``/``lines`` say where each row came
    from), ``measurement_paths``, ``origin_given`` ((lat, lon, h) rad/m or None),
    ``extra`` (unknown keys), ``lines`` (key -> line in mission.json), ``problems``
    (findings of the lazily read data files). IMU, GPS and trajectory records are read
    on first use by :meth:`imu`, :meth:`gps`, :meth:`trajectory` and cached.
    """

    def __init__(self, path, crs, camera, camera_path, strips, ground_points, ground_points_path,
                 measurements, measurement_paths, origin_given=None, extra=None, lines=None):
        self.path = path
        self.folder = os.path.dirname(path)
        self.crs = crs
        self.camera = camera
        self.camera_path = camera_path
        self.strips = strips
        self.ground_points = ground_points
        self.ground_points_path = ground_points_path
        self.measurements = measurements
        self.measurement_paths = measurement_paths
        self.origin_given = origin_given
        self.extra = extra or {}
        self.lines = lines or {}
        self.problems = []
        self._cache = {}
        self._origin = origin_given

    # strips ---------------------------------------------------------------------
    @property
    def strip_names(self):
        return [s.name for s in self.strips]

    def strip(self, name) -> StripDefinition:
        for s in self.strips:
            if s.name == name:
                return s
        raise KeyError(f"mission has no strip {name!r} (strips: {', '.join(self.strip_names)})")

    def _load(self, kind, name, reader):
        key = (kind, name)
        if key not in self._cache:
            s = self.strip(name)
            p = getattr(s, f"{kind}_path")
            if p is None:
                self._cache[key] = None
            else:
                self._cache[key] = reader(p, self.problems)
        return self._cache[key]

    def imu(self, name) -> ImuRecord | None:
        """ImuRecord of strip ``name`` (None if the strip has no imu)."""
        return self._load("imu", name, read_imu)

    def gps(self, name) -> GpsRecord | None:
        """GpsRecord of strip ``name`` (None if the strip has no gps)."""
        return self._load("gps", name, read_gps)

    def trajectory(self, name):
        """Trajectory (IMU centre) of strip ``name`` (None if the strip has none)."""
        return self._load("trajectory", name, read_trajectory)

    # frames -----------------------------------------------------------------------
    @property
    def origin(self):
        """(lat, lon, h) rad, rad, m of the m frame (docs/formats.md, section 1)."""
        if self._origin is None:
            lat, lon, h = [], [], []
            for s in self.strips:
                g = self.gps(s.name)
                if g is not None:
                    lat.append(g.lat), lon.append(g.lon), h.append(g.h)
                else:
                    tr = self.trajectory(s.name)
                    lat.append(tr.lat), lon.append(tr.lon), h.append(tr.h)
            lat, lon, h = (np.concatenate(v) for v in (lat, lon, h))
            mlon = float(np.angle(np.mean(np.exp(1j * lon))))      # safe across +-180 deg
            self._origin = (float(np.mean(lat)), mlon, float(np.mean(h)))
        return self._origin

    def frame(self):
        """The m frame (LocalFrame at :attr:`origin`)."""
        if "frame" not in self._cache:
            from ..geodesy.local_frame import LocalFrame
            self._cache["frame"] = LocalFrame(*self.origin)
        return self._cache["frame"]

    def mission_crs(self):
        """MissionCrs of the mission CRS bound to the m frame."""
        if "crs" not in self._cache:
            from ..geodesy.crs import MissionCrs
            self._cache["crs"] = MissionCrs(self.crs, self.frame())
        return self._cache["crs"]

    def __repr__(self):
        return f"Mission({self.path!r}, strips={self.strip_names}, crs={self.crs!r})"


def select_strip(mission: Mission, strip=None, channel=None):
    """(name, StripDefinition) of ``strip`` (default the first strip) after checking that
    the mission has it and, for a ``channel`` (a channel name or a view the camera has,
    :meth:`..geometry.camera.Camera.resolve_channel`), that its camera has that channel
    and the strip an image of it; an InputError naming STRIP or CHANNEL otherwise (the
    products of one channel and the Processing dialog's parameter check)."""
    if not mission.strips:
        raise InputError(f"{mission.path}: the mission has no strips")
    strip = strip or mission.strips[0].name
    if strip not in mission.strip_names:
        raise InputError(f"STRIP: the mission has no strip {strip!r} (strips: {', '.join(mission.strip_names)})")
    sdef = mission.strip(strip)
    if channel is not None:
        try:
            channel = sdef.camera.resolve_channel(channel)
        except KeyError:
            raise InputError(f"CHANNEL: camera {sdef.camera.name!r} of strip {strip} has no channel {channel!r} "
                             f"(channels: {', '.join(sdef.camera.channels)})") from None
        if channel not in sdef.images:
            raise InputError(f"{sdef.path}: strip {strip} has no image of channel {channel!r}")
    return strip, sdef


def _check_crs(doc, crs):
    from osgeo import osr
    srs = osr.SpatialReference()
    try:
        ok = srs.SetFromUserInput(crs) == 0
    except RuntimeError as exc:
        ok, msg = False, str(exc).strip()
    else:
        msg = "not a CRS OSR understands"
    if not ok:
        raise doc.error(f"CRS {crs!r}: {msg}", "crs")


def load_mission(path, open_images=True) -> Mission:
    """Load mission.json (or the folder holding it) with camera(s), strip definitions,
    ground points and measurements. ``open_images``: set every strip's
    ``line_times.n_lines`` from its first raster when GDAL can open it. Raises
    MissionFileError for unreadable or invalid files; IMU/GPS/trajectory files are read
    lazily."""
    mpath = find_mission_json(path)
    doc = read_json(mpath, "mission.json")
    check_format(doc, FORMAT)
    d = doc.data
    crs = get(doc, d, "crs", "str")
    _check_crs(doc, crs)
    origin = None
    if "origin" in d:
        o = get(doc, d, "origin", "vec3")
        if abs(o[0]) > 90 or abs(o[1]) > 360:
            raise doc.error(f"origin {o} is not (lat deg, lon deg, h m)", "origin")
        origin = (float(np.radians(o[0])), float(np.radians(o[1])), float(o[2]))
    cams = {}

    def camera_at(p):
        if p not in cams:
            cams[p] = read_camera(p)
        return cams[p]

    cam_path = resolve(doc, get(doc, d, "camera", "str")) if "camera" in d else None
    camera = camera_at(cam_path) if cam_path else None
    rels = get(doc, d, "strips", "list")
    if not rels:
        raise doc.error("the mission has no strips", "strips")
    strips, names = [], {}
    for i, rel in enumerate(rels):
        sp = resolve(doc, get(doc, {"s": rel}, "s", "str", "strips", i))
        s = read_strip(sp)
        if s.name in names:
            raise MissionFileError(sp, f"strip name '{s.name}' already used by {names[s.name]}",
                                   line=s.line("name"), column="name")
        names[s.name] = sp
        if s.camera_path:
            s.camera = camera_at(s.camera_path)
        elif camera is not None:
            s.camera = camera
        else:
            raise MissionFileError(sp, "no camera: neither strip.json nor mission.json names one",
                                   line=1)
        if open_images and s.line_times.n_lines is None:
            for img in s.images.values():
                try:
                    s.line_times.n_lines = image_size(img)[0]
                    break
                except MissionFileError:
                    continue
        strips.append(s)
    if camera is None:
        camera, cam_path = strips[0].camera, strips[0].camera_path
    gp_path = resolve(doc, get(doc, d, "ground_points", "str")) if d.get("ground_points") else None
    gps = read_ground_points(gp_path) if gp_path else GroundPoints.empty()
    mrel = d.get("measurements", [])
    if isinstance(mrel, str):
        mrel = [mrel]
    mrel = get(doc, {"measurements": mrel}, "measurements", "list")
    mpaths = [resolve(doc, get(doc, {"m": r}, "m", "str", "measurements", i)) for i, r in enumerate(mrel)]
    meas = Measurements.concatenate([read_measurements(p) for p in mpaths])
    return Mission(mpath, crs, camera, cam_path, strips, gps, gp_path, meas, mpaths, origin,
                   {k: v for k, v in d.items() if k not in _KNOWN}, {k: doc.line(k) for k in d})


# writing ---------------------------------------------------------------------------
@dataclass
class StripData:
    """In-memory content of one strip, for :func:`write_mission`.

    ``images``: channel -> (lines, detectors) array (written as GeoTIFF) or an existing
    raster path (referenced, not copied); ``line_times``: LineTimes; ``imu`` / ``gps`` /
    ``trajectory``: records or None; lever arms (3,) m in b; ``boresight`` (3,) rad;
    ``trajectory_format``: "csv" or "sbet"; ``extra``: more strip.json keys.
    """

    name: str
    images: dict
    line_times: LineTimes
    imu: ImuRecord | None = None
    gps: GpsRecord | None = None
    trajectory: object = None
    lever_arm_camera: np.ndarray = field(default_factory=lambda: np.zeros(3))
    lever_arm_gps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    boresight: np.ndarray = field(default_factory=lambda: np.zeros(3))
    trajectory_format: str = "csv"
    extra: dict = field(default_factory=dict)


def write_strip_data(folder, data: StripData, camera_path=None) -> str:
    """Write a strip folder (images, imu.csv, gps.csv, trajectory, strip.json); returns
    the strip.json path."""
    folder = os.path.abspath(os.fspath(folder))
    images = {}
    for ch, img in data.images.items():
        if isinstance(img, (str, os.PathLike)):
            images[ch] = os.path.abspath(os.fspath(img))
        else:
            images[ch] = os.path.join(folder, f"{ch}.tif")
            write_image(images[ch], img)
    imu_p = gps_p = tr_p = None
    if data.imu is not None:
        imu_p = os.path.join(folder, "imu.csv")
        write_imu(imu_p, data.imu)
    if data.gps is not None:
        gps_p = os.path.join(folder, "gps.csv")
        write_gps(gps_p, data.gps)
    if data.trajectory is not None:
        tr_p = os.path.join(folder, "trajectory.out" if data.trajectory_format == "sbet" else "trajectory.csv")
        write_trajectory(tr_p, data.trajectory)
    sd = StripDefinition(os.path.join(folder, "strip.json"), data.name, images, data.line_times,
                         camera_path=camera_path, imu_path=imu_p, gps_path=gps_p, trajectory_path=tr_p,
                         lever_arm_camera=np.asarray(data.lever_arm_camera, float),
                         lever_arm_gps=np.asarray(data.lever_arm_gps, float),
                         boresight=np.asarray(data.boresight, float), extra=dict(data.extra))
    return write_strip(sd.path, sd)


def write_mission_json(path, crs, strip_paths, camera_path=None, ground_points_path=None,
                       measurement_paths=(), origin=None, extra=None) -> str:
    """Write mission.json atomically; paths are made relative to its folder; ``origin``
    (lat, lon, h) in rad, rad, m or None (then omitted: mean GPS position)."""
    path = os.path.abspath(os.fspath(path))
    folder = os.path.dirname(path)

    def rel(p):
        return os.path.relpath(os.path.join(folder, p), folder).replace(os.sep, "/")

    d = {"format": FORMAT, "crs": str(crs)}
    if origin is not None:
        d["origin"] = [float(np.degrees(origin[0])), float(np.degrees(origin[1])), float(origin[2])]
    if camera_path:
        d["camera"] = rel(camera_path)
    d["strips"] = [rel(p) for p in strip_paths]
    if ground_points_path:
        d["ground_points"] = rel(ground_points_path)
    d["measurements"] = [rel(p) for p in measurement_paths]
    d.update(extra or {})
    write_json(path, d)
    return path


def write_mission(folder, *, crs, camera, strips, ground_points=None, measurements=None,
                  origin=None, extra=None) -> str:
    """Write a complete mission folder and return the path of its mission.json.

    Layout: ``mission.json``, ``camera.json``, ``<strip>/strip.json`` (camera
    ``../camera.json``), ``<strip>/<channel>.tif``, ``<strip>/imu.csv``, ``gps.csv``,
    ``trajectory.csv`` (or ``trajectory.out``), ``ground_points.csv``,
    ``measurements.csv``. ``strips``: list of :class:`StripData`; ``ground_points``:
    GroundPoints or None; ``measurements``: Measurements or None; ``origin``: (lat, lon,
    h) rad/m or None.
    """
    folder = os.path.abspath(os.fspath(folder))
    os.makedirs(folder, exist_ok=True)
    cam_p = write_camera(os.path.join(folder, "camera.json"), camera)
    strip_paths = []
    for s in strips:
        strip_paths.append(write_strip_data(os.path.join(folder, s.name), s, cam_p))
    gp_p = None
    if ground_points is not None:
        gp_p = os.path.join(folder, "ground_points.csv")
        write_ground_points(gp_p, ground_points)
    m_paths = []
    if measurements is not None:
        m_paths.append(os.path.join(folder, "measurements.csv"))
        write_measurements(m_paths[0], measurements)
    return write_mission_json(os.path.join(folder, "mission.json"), crs, strip_paths, cam_p, gp_p,
                              m_paths, origin, extra)
