"""docs/formats.md, section 7: the mission written by hand is valid and its
measurements are the projections of its ground points (the page is right)."""
import json
import re
from pathlib import Path

import numpy as np
from osgeo import gdal

from threeline.core.geometry.projection import ground_to_image
from threeline.core.ins.orientation import strip_models
from threeline.core.io.mission_io import load_mission
from threeline.core.io.validation import validate_mission

DOC = Path(__file__).resolve().parents[2] / "docs" / "formats.md"
BLOCK = re.compile(r"^```\w+ file=(\S+)\n(.*?)^```$", re.S | re.M)


def _write_example(folder):
    blocks = BLOCK.findall(DOC.read_text(encoding="utf-8"))
    names = [name for name, _ in blocks]
    assert sorted(names) == sorted(["mission.json", "camera.json", "strip01/strip.json", "strip01/trajectory.csv",
                                    "ground_points.csv", "measurements.csv"]), names
    for name, text in blocks:
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    # the images the page leaves to the user: blank rasters of the documented size
    camera = json.loads((folder / "camera.json").read_text(encoding="utf-8"))
    strip = json.loads((folder / "strip01" / "strip.json").read_text(encoding="utf-8"))
    detectors = {c["name"]: c["detectors"] for c in camera["channels"]}
    for channel, image in strip["images"].items():
        ds = gdal.GetDriverByName("GTiff").Create(str(folder / "strip01" / image), detectors[channel], 900, 1,
                                                  gdal.GDT_Byte)
        ds.GetRasterBand(1).Fill(100)
        ds = None
    return folder / "mission.json"


def test_hand_written_mission_validates(tmp_path):
    report = validate_mission(str(_write_example(tmp_path)))
    assert report["ok"] is True and report["problems"] == [], report


def test_hand_written_measurements_are_the_projections(tmp_path):
    mission = load_mission(str(_write_example(tmp_path)))
    model = strip_models(mission)["strip01"]
    gp = mission.ground_points
    X = mission.mission_crs().crs_to_m(gp.xyz)
    m = mission.measurements
    assert len(m) == 9 and set(m.channel) == {"forward", "nadir", "backward"}
    for channel in ("forward", "nadir", "backward"):
        line, sample, flags = ground_to_image(model, channel, X)
        assert np.all(flags == 0)
        for i, pid in enumerate(gp.ids):
            k = (m.ids == pid) & (m.channel == channel)
            assert k.sum() == 1, (pid, channel)
            np.testing.assert_allclose([m.line[k][0], m.sample[k][0]], [line[i], sample[i]], atol=0.05,
                                       err_msg=f"{pid} {channel}")
