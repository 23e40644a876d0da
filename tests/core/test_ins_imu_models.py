"""The IMU stochastic models live in core/ins (core/ins/imu_models.py): the filter, the
simulator and the Processing enums read one definition."""
import ast
import pathlib

import numpy as np

from threeline.core.ins import imu_models
from threeline.core.ins.imu_models import GRADE_OPTIONS, IMU_GRADES, ImuErrorModel, get_grade
from threeline.core.simulation import imu_errors

CORE_INS = pathlib.Path(imu_models.__file__).parent


def test_core_ins_does_not_import_the_simulator():
    """No upward edge: no module of core/ins imports core/simulation."""
    for path in CORE_INS.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                mod = ("." * node.level) + (node.module or "")
                assert "simulation" not in mod, f"{path.name} imports {mod}"


def test_one_grade_table_and_option_list():
    assert imu_errors.IMU_GRADES is IMU_GRADES and imu_errors.get_grade is get_grade
    assert sorted(GRADE_OPTIONS) == sorted(IMU_GRADES) and GRADE_OPTIONS[0] == "navigation"
    assert len(set(GRADE_OPTIONS)) == len(GRADE_OPTIONS)


def test_filter_model_from_the_grade():
    g = get_grade("tactical")
    m = ImuErrorModel.preset("tactical")
    assert m.name == "tactical"
    assert np.isclose(m.arw, g.gyro_arw_deg_sqrt_h * np.pi / 180 / 60)
    assert np.isclose(m.gyro_bias_sigma, np.hypot(1.0, 0.35) * np.pi / 180 / 3600)
    assert np.isclose(m.accel_bias_sigma, np.hypot(1000.0, 50.0) * 9.80665e-6)
    assert m.gyro_corr_time == 300.0
