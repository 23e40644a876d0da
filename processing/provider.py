"""The ``threeline`` Processing provider.

To add an algorithm: write ``processing/algorithms/<name>.py`` with a
``ThreeLineAlgorithm`` subclass and append the class to ``ALGORITHMS``. The models of
``models/*.model3`` (written by scripts/build_models.py) are loaded too: they appear in
the toolbox under ThreeLine > Models (e.g. ``threeline:chain``).
"""

import os

from qgis.core import QgsApplication, QgsMessageLog, QgsProcessingModelAlgorithm, QgsProcessingProvider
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
PLUGIN_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ICON_PATH = os.path.join(PLUGIN_DIR, "icons", "threeline.svg")
MODELS_DIR = os.path.join(PLUGIN_DIR, "models")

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
        # a model's children are resolved through the registry: the models come with the
        # refresh that follows the provider's registration (plugin.initProcessing)
        if QgsApplication.processingRegistry().providerById(self.id()) is not None:
            for model in load_models():
                self.addAlgorithm(model)


def load_models(folder=MODELS_DIR):
    """The shipped models (``models/*.model3``), in file-name order; a file that does not
    load is reported in the message log and left out."""
    models = []
    names = sorted(n for n in os.listdir(folder) if n.endswith(".model3")) if os.path.isdir(folder) else []
    for name in names:
        model = QgsProcessingModelAlgorithm()
        if not model.fromFile(os.path.join(folder, name)):
            QgsMessageLog.logMessage("{}: not a Processing model".format(name), "ThreeLine")
            continue
        models.append(model)
    return models
