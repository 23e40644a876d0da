"""Scoped QGIS Processing enums that work from QGIS 3.22 (PyQt5) to QGIS 4 (Qt6).

QGIS 3.36 moved these enums into ``Qgis`` (``Qgis.ProcessingNumberParameterType``,
...) and QGIS 4 drops the unscoped names (``QgsProcessingParameterNumber.Integer``);
QGIS 3.22 has only the class-scoped names (``QgsProcessingParameterNumber.Type.Integer``).
Each constant takes the ``Qgis`` enum where it exists, else the 3.22 scoped one, so
the algorithms never spell an unscoped enum (tests/integration/test_qt6_enums.py).
"""

from qgis.core import Qgis, QgsProcessing, QgsProcessingParameterDefinition, QgsProcessingParameterFile
from qgis.core import QgsMapLayerType, QgsProcessingParameterNumber


def _scoped(new_enum, new_member, old_enum, old_member):
    """``Qgis.<new_enum>.<new_member>`` when this QGIS has it, else ``old_enum.<old_member>``."""
    enum = getattr(Qgis, new_enum, None)
    if enum is not None and hasattr(enum, new_member):
        return getattr(enum, new_member)
    return getattr(old_enum, old_member)


INTEGER = _scoped("ProcessingNumberParameterType", "Integer", QgsProcessingParameterNumber.Type, "Integer")
DOUBLE = _scoped("ProcessingNumberParameterType", "Double", QgsProcessingParameterNumber.Type, "Double")
FILE = _scoped("ProcessingFileParameterBehavior", "File", QgsProcessingParameterFile.Behavior, "File")
FOLDER = _scoped("ProcessingFileParameterBehavior", "Folder", QgsProcessingParameterFile.Behavior, "Folder")
TYPE_FILE = _scoped("ProcessingSourceType", "File", QgsProcessing.SourceType, "TypeFile")
TYPE_RASTER = _scoped("ProcessingSourceType", "Raster", QgsProcessing.SourceType, "TypeRaster")
TYPE_VECTOR_POINT = _scoped("ProcessingSourceType", "VectorPoint", QgsProcessing.SourceType, "TypeVectorPoint")
TYPE_VECTOR_LINE = _scoped("ProcessingSourceType", "VectorLine", QgsProcessing.SourceType, "TypeVectorLine")
LAYER_VECTOR = _scoped("LayerType", "Vector", QgsMapLayerType, "VectorLayer")
LAYER_RASTER = _scoped("LayerType", "Raster", QgsMapLayerType, "RasterLayer")
FLAG_ADVANCED = _scoped("ProcessingParameterFlag", "Advanced", QgsProcessingParameterDefinition.Flag, "FlagAdvanced")
FLAG_OPTIONAL = _scoped("ProcessingParameterFlag", "Optional", QgsProcessingParameterDefinition.Flag, "FlagOptional")


def advanced(parameter):
    """``parameter`` with the Advanced flag set (folded under "Advanced parameters" in the
    dialog), for chaining inside ``addParameter``."""
    parameter.setFlags(parameter.flags() | FLAG_ADVANCED)
    return parameter


def _field_type(meta_name, variant_name):
    """A QgsField type: QMetaType.Type from QGIS 3.38 (and in QGIS 4, where QVariant has no
    Type), QVariant.Type before (QGIS 3.22 takes only that)."""
    if Qgis.versionInt() >= 33800:
        from qgis.PyQt.QtCore import QMetaType
        return getattr(QMetaType.Type, meta_name)
    from qgis.PyQt.QtCore import QVariant
    return getattr(QVariant.Type, variant_name)


FIELD_STRING = _field_type("QString", "String")
FIELD_INT = _field_type("Int", "Int")
FIELD_DOUBLE = _field_type("Double", "Double")
