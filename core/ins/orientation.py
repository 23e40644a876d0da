"""The oriented strips of a mission: one :class:`PushbroomModel` per strip.

This is the one strip -> sensor-model constructor behind every product (rectification,
point determination, DTM, ortho, the measurement dock) and the tie-point prediction.
It follows the ``CALIBRATION`` rule of docs/formats.md, section 6:

* no calibration: direct georeferencing with the strips' a priori boresight and lever
  arms (strip.json) and no INS/GPS corrections;
* a ``calibration.json`` (a file, or a folder holding one but no corrected
  trajectories, e.g. a simulated mission's ``truth/``): its boresight, lever arms,
  interior orientation and per-strip corrections are applied to the strip's stored
  trajectory (docs/formats.md, section 3, eq. 2). A strip given only as raw IMU/GPS is mechanized
  with the calibration's GPS lever arm and INS terms fed into the integration
  (:func:`..ins.integration.mechanize_strips`), so its INS terms are not applied a
  second time; its GPS terms are;
* an adjustment output folder (``calibration.json`` + ``strips/<name>/trajectory.csv``):
  the corrected trajectories, which already carry the adjusted INS and GPS terms
  (:func:`..adjustment.outputs.corrected_trajectory`), with the calibration's
  boresight, lever arms and interior orientation.

``trajectories`` ({strip: Trajectory} or the OUTPUT_FOLDER of threeline:mechanize)
replaces the stored trajectories of the strips it names (raw-only strips are then not
mechanized again).
"""
from __future__ import annotations

import dataclasses
import os

from ..errors import InputError
from ..geometry.calibration import Calibration
from ..geometry.sensor_model import PushbroomModel
from ..geometry.trajectory import TrajectoryInterpolator
from ..io.names import join_name
from ..progress import Progress


def read_trajectories_folder(mission, folder, names=None) -> dict:
    """{strip: Trajectory} from ``folder/<strip>/trajectory.csv`` (threeline:mechanize's
    OUTPUT_FOLDER, or an adjustment's ``strips/`` folder) for ``names`` (default all)."""
    from ..io.trajectory_io import read_trajectory
    out = {}
    for s in mission.strips:
        if names is not None and s.name not in names:
            continue
        path = join_name(folder, s.name, "trajectory.csv")
        if not os.path.isfile(path):
            raise InputError(f"{path}: no trajectory of strip {s.name} in {folder}")
        out[s.name] = read_trajectory(path)
    return out


def load_calibration(calibration):
    """(Calibration or None, folder of corrected trajectories or None) of a CALIBRATION
    value: None/"" (direct georeferencing), a Calibration, a calibration.json or a folder
    holding one (an adjustment output folder when it has ``strips/``)."""
    if calibration is None or isinstance(calibration, Calibration):
        return calibration, None
    path = os.fspath(calibration)
    if not path:
        return None, None
    from ..io.calibration_io import calibration_path, read_calibration
    cal = read_calibration(calibration_path(path))
    folder = os.path.join(path, "strips") if os.path.isdir(path) else None
    return cal, folder if folder and os.path.isdir(folder) else None


def strip_models(mission, calibration=None, trajectories=None, ins_grade="navigation", names=None,
                 progress=None, warnings=None) -> dict:
    """{strip name: PushbroomModel} of the strips of a loaded mission (``names``: only
    those) with the orientation of ``calibration`` (see the module docstring).
    ``progress``: a :class:`..progress.Progress` or feedback for the mechanization of
    raw strips (messages, cancel)."""
    progress = Progress.wrap(progress)
    cal, corrected_folder = load_calibration(calibration)
    wanted = [s for s in mission.strips if names is None or s.name in names]
    if isinstance(trajectories, (str, os.PathLike)) and os.fspath(trajectories):
        trajectories = read_trajectories_folder(mission, os.fspath(trajectories), [s.name for s in wanted])
    trajectories = dict(trajectories or {})
    mechanized = set()
    if corrected_folder is not None:
        trajectories.update(read_trajectories_folder(mission, corrected_folder, [s.name for s in wanted]))
    else:
        raw = [s.name for s in wanted
               if s.name not in trajectories and s.trajectory_path is None and s.imu_path and s.gps_path]
        if raw:
            from .integration import mechanize_strips
            progress.info(f"{', '.join(raw)}: no trajectory; mechanizing the raw IMU/GPS "
                          f"(EKF + RTS, {ins_grade} noise model)")
            trajectories.update(mechanize_strips(mission, method="ekf", model=ins_grade, calibration=cal,
                                                 names=raw, warnings=warnings, progress=progress))
            mechanized.update(raw)
    frame = mission.frame()
    models = {}
    for s in wanted:
        traj = trajectories.get(s.name) or mission.trajectory(s.name)
        if traj is None:
            raise InputError(f"strip {s.name}: no trajectory and no raw IMU/GPS to mechanize")
        cam = s.camera
        bore, la_c, la_g, corr = s.boresight, s.lever_arm_camera, s.lever_arm_gps, None
        if cal is not None:
            bore, la_c, la_g = cal.boresight, cal.lever_arm_camera, cal.lever_arm_gps
            if cal.camera:
                cam = cam.with_interior(cal.camera.get("focal_length_mm"), cal.camera.get("principal_point_mm"))
            if corrected_folder is None:
                corr = cal.strips.get(s.name)
                if corr is not None and s.name in mechanized:
                    # the INS terms went into the mechanization; the GPS terms did not
                    corr = dataclasses.replace(corr, ins={k: 0.0 for k in corr.ins}, extra={})
        models[s.name] = PushbroomModel(cam, s.line_times, TrajectoryInterpolator(traj, frame), la_c, la_g,
                                        bore, corr, n_lines=s.line_times.n_lines, name=s.name)
    return models
