"""An open mission in the desktop: the loaded mission, its oriented strips, the
surface, the measurement store and the images, shared by the mission layers, the
measurement dock and "Adjust now". No math here: every computation is a core call."""

import os

import numpy as np

from ..core.adjustment.attitude_series import attitude_correction_series
from ..core.geometry.footprint import mission_surface
from ..core.geometry.pose_table import PoseTable
from ..core.geometry.projection import OK, ground_to_image
from ..core.ins.orientation import strip_models
from ..core.io.image_io import read_image
from ..core.io.mission_io import load_mission
from ..core.measurement.store import MeasurementStore
from ..core.measurement.transfer import LinkedViews

DIRECT = ""          # CALIBRATION value of direct georeferencing (docs/formats.md, section 6)


class MissionSession:
    """``mission_path``: mission.json or its folder; ``store_path``: the measurement
    store (created, with the mission's own measurements imported, when new);
    ``calibration``: a CALIBRATION value (empty: direct georeferencing);
    ``dem``: a DEM for the ray casting (None: the mean plane of the ground points)."""

    def __init__(self, mission_path, store_path, calibration=DIRECT, dem=None):
        self.mission = load_mission(mission_path)
        self.mission_path = self.mission.path
        new = not os.path.exists(store_path)
        self.store = MeasurementStore(store_path)
        if new:
            for p in self.mission.measurement_paths:
                self.store.import_csv(p)
        self.dem = dem
        self.surface = mission_surface(self.mission, dem)
        self.calibration = calibration or DIRECT
        self._models = {}
        self._links = {}
        self._images = {}
        self._adjusted = {}        # folder -> {"models", "corrected"} of an "Adjust now" run
        self._series = {}          # (folder, strip) -> attitude correction series
        crs = self.mission.mission_crs()
        gp = self.mission.ground_points
        self.ground_m = dict(zip(gp.ids, crs.crs_to_m(gp.xyz))) if len(gp) else {}
        self.roles = dict(zip(gp.ids, gp.role)) if len(gp) else {}

    @property
    def name(self):
        return os.path.basename(self.mission.folder)

    @property
    def strip_names(self):
        return self.mission.strip_names

    def channels(self, strip):
        return list(self.mission.strip(strip).camera.channel_names)

    def close(self):
        self.store.close()

    # orientation ---------------------------------------------------------------
    def set_orientation(self, calibration):
        """Switch to another CALIBRATION (empty: direct georeferencing)."""
        calibration = calibration or DIRECT
        if calibration != self.calibration:
            self.calibration = calibration
            self._models.clear()
            self._links.clear()

    def set_dem(self, dem):
        self.dem = dem or None
        self.surface = mission_surface(self.mission, self.dem)
        self._links.clear()

    def use_adjustment(self, folder, models, corrected):
        """An "Adjust now" result in memory: ``models`` {strip: the adjusted
        PushbroomModel}, ``corrected`` {strip: corrected Trajectory}, the same the
        output ``folder`` holds, so switching to it reads nothing back."""
        # only the latest run is held (each holds its strips' trajectories)
        self._adjusted = {folder: {"models": dict(models), "corrected": dict(corrected)}}

    def model(self, strip):
        """The strip's PushbroomModel with the current orientation and cached poses."""
        if strip not in self._models:
            held = self._adjusted.get(self.calibration, {}).get("models", {})
            raw = held.get(strip) or strip_models(self.mission, self.calibration or None, names=[strip])[strip]
            self._models[strip] = PoseTable(raw, outside="model")
        return self._models[strip]

    def adjustment_trajectories(self, margin_s=5.0, margin_lines=200):
        """{strip: stored Trajectory} cut to the strip's scan lines and a margin (more
        than the `PoseTable`'s): what the adjustment and its outputs need."""
        out = {}
        for sd in self.mission.strips:
            tr = self.mission.trajectory(sd.name) if sd.trajectory_path else None
            if tr is None:
                continue
            lt = sd.line_times
            t0, t1 = (float(v) for v in lt.time(np.array([0.0, lt.n_lines - 1.0])))
            pad = max(margin_s, margin_lines * abs(t1 - t0) / max(lt.n_lines - 1, 1))
            out[sd.name] = tr.between(t0 - pad, t1 + pad)
        return out

    def attitude_series(self, folder, strip):
        """The adjustment's attitude correction of ``strip`` over time
        (`core.adjustment.attitude_series`), or None; computed once per folder."""
        key = (folder, strip)
        if key not in self._series:
            corr = self._adjusted.get(folder, {}).get("corrected", {}).get(strip)
            self._series[key] = attitude_correction_series(self.mission, folder, strip, corrected=corr)
        return self._series[key]

    def models(self):
        return {s: self.model(s) for s in self.strip_names}

    def link(self, strip):
        if strip not in self._links:
            self._links[strip] = LinkedViews(self.model(strip), self.surface)
        return self._links[strip]

    def image_path(self, strip, channel):
        return self.mission.strip(strip).images[channel]

    def image(self, strip, channel):
        key = (strip, channel)
        if key not in self._images:
            self._images[key] = read_image(self.image_path(strip, channel))
        return self._images[key]

    # points -------------------------------------------------------------------------
    def point_ids(self):
        """Every point: the ground points, the store's own points and every measured id."""
        ids = list(self.roles)
        extra = self.store.points()
        ids += [p for p in extra if p not in self.roles]
        ids += sorted({m.point_id for m in self.store.all()} - set(ids))
        return ids

    def role(self, point_id):
        if point_id in self.roles:
            return self.roles[point_id]
        return self.store.points().get(point_id, "tie")

    def predicted(self, strip, point_id, channel, line_guess=None):
        """(line, sample) of a point with ground coordinates in a channel, or None."""
        X = self.ground_m.get(point_id)
        if X is None:
            return None
        l, s, f = ground_to_image(self.model(strip), channel, X[None],
                                  line_guess=None if line_guess is None else np.array([line_guess]),
                                  search=line_guess is None)
        if f[0] != OK:
            return None
        return float(l[0]), float(s[0])
