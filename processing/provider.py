"""The ``threeline`` Processing provider.

To add an algorithm: write ``processing/algorithms/<name>.py`` with a
``ThreeLineAlgorithm`` subclass and append the class to ``ALGORITHMS``.
"""

import os

from qgis.core import QgsProcessingProvider
from qgis.PyQt.QtGui import QIcon

from .algorithms.aerotriangulate import AerotriangulateAlgorithm
from .algorithms.dtm import DtmAlgorithm
from .algorithms.intersect import IntersectAlgorithm
from .algorithms.mechanize import MechanizeAlgorithm
from .algorithms.mosaic import MosaicAlgorithm
from .algorithms.ortho import OrthoAlgorithm
from .algorithms.rectify import RectifyAlgorithm
from .algorithms.simulate_mission import SimulateMissionAlgorithm
from .algorithms.tiepoints import TiePointsAlgorithm
from .algorithms.validate_mission import ValidateMissionAlgorithm

PROVIDER_ID = "threeline"
ICON_PATH = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "icons", "threeline.svg")

ALGORITHMS = [
    ValidateMissionAlgorithm,
    SimulateMissionAlgorithm,
    MechanizeAlgorithm,
    TiePointsAlgorithm,
    AerotriangulateAlgorithm,
    IntersectAlgorithm,
    RectifyAlgorithm,
    DtmAlgorithm,
    OrthoAlgorithm,
    MosaicAlgorithm,
]


class ThreeLineProvider(QgsProcessingProvider):
    def id(self):
        return PROVIDER_ID

    def name(self):
        return "ThreeLine"

    def longName(self):  # noqa: N802
        return "ThreeLine: airborne three-line pushbroom imagery with GPS/INS"

    def icon(self):
        return QIcon(ICON_PATH)

    def svgIconPath(self):  # noqa: N802
        return ICON_PATH

    def loadAlgorithms(self):  # noqa: N802
        for cls in ALGORITHMS:
            self.addAlgorithm(cls())
