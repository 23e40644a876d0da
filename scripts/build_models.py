"""Write the Processing models shipped with the plugin (``models/*.model3``) from the
QGIS model API, so that a change of an algorithm's parameters is one edit here:

    make profile && QT_QPA_PLATFORM=offscreen PYTHONPATH=build/qgis-config/profiles/default/python/plugins \
        .venv/bin/python scripts/build_models.py

``models/threeline_chain.model3`` (``threeline:chain``, toolbox ThreeLine > Models): the
mission -> threeline:mechanize -> threeline:tiepoints (TRAJECTORIES = the mechanization)
-> threeline:aerotriangulate (TRAJECTORIES = the same mechanization, MEASUREMENTS = the
tie points) -> threeline:rectify, threeline:dtm and threeline:ortho (CALIBRATION = the
adjustment folder, TRAJECTORIES = the mechanization; the ortho on the DTM step's output).
Each step consumes the previous one's outputs; the mechanization runs once.
"""
import os
import sys

from qgis.core import (
    QgsApplication,
    QgsProcessing,
    QgsProcessingModelAlgorithm,
    QgsProcessingModelChildAlgorithm,
    QgsProcessingModelChildParameterSource,
    QgsProcessingModelOutput,
    QgsProcessingModelParameter,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
)
from qgis.PyQt.QtCore import QPointF

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from threeline_path import import_threeline  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS = os.path.join(ROOT, "models")
CHANNELS = ["forward", "nadir", "backward"]


def param(name):
    return [QgsProcessingModelChildParameterSource.fromModelParameter(name)]


def child_output(child, output):
    return [QgsProcessingModelChildParameterSource.fromChildOutput(child, output)]


def static(value):
    return [QgsProcessingModelChildParameterSource.fromStaticValue(value)]


def step(model, child_id, alg_id, description, sources, outputs=(), x=0):
    """Add child ``child_id`` running ``alg_id`` with ``sources`` {parameter: sources};
    ``outputs``: (child output, model output name, description) made final outputs."""
    child = QgsProcessingModelChildAlgorithm(alg_id)
    child.setChildId(child_id)
    child.setDescription(description)
    child.setPosition(QPointF(300 + x, 100 + 120 * len(model.childAlgorithms())))
    for name, value in sources.items():
        child.addParameterSources(name, value)
    model_outputs = {}
    for out_name, name, label in outputs:
        out = QgsProcessingModelOutput(name, label)
        out.setChildId(child_id)
        out.setChildOutputName(out_name)
        out.setDefaultValue(QgsProcessing.TEMPORARY_OUTPUT)   # the model runs with its inputs alone
        model_outputs[name] = out
    child.setModelOutputs(model_outputs)
    model.addChildAlgorithm(child)
    return child_id


def chain_model():
    model = QgsProcessingModelAlgorithm("chain", "Models", "models")
    model.setHelpContent({"ALG_DESC": "The ThreeLine chain: GPS/INS mechanization, automatic tie points, "
                                      "aerotriangulation with system calibration, a rectified image, the DTM by "
                                      "dense matching and an ortho image of one channel of the first strip on "
                                      "that DTM (docs/models.md)."})
    inputs = [
        QgsProcessingParameterFile("MISSION", "Mission (mission.json)", behavior=QgsProcessingParameterFile.File,
                                   extension="json"),
        QgsProcessingParameterEnum("CHANNEL", "Channel of the rectified and ortho images", options=CHANNELS,
                                   defaultValue="nadir", usesStaticStrings=True),
    ]
    for i, p in enumerate(inputs):
        component = QgsProcessingModelParameter(p.name())
        component.setPosition(QPointF(80, 100 + 120 * i))
        model.addModelParameter(p, component)
    # the mechanization and the tie points go to temporary outputs: the model's results
    # are the adjustment and the images (each child's log names its files)
    mech = step(model, "mechanize", "threeline:mechanize", "Mechanize GPS/INS", {"MISSION": param("MISSION")})
    ties = step(model, "tiepoints", "threeline:tiepoints", "Automatic tie points",
                {"MISSION": param("MISSION"), "TRAJECTORIES": child_output(mech, "OUTPUT_FOLDER")})
    adj = step(model, "aerotriangulate", "threeline:aerotriangulate", "Aerotriangulation",
               {"MISSION": param("MISSION"), "TRAJECTORIES": child_output(mech, "OUTPUT_FOLDER"),
                "MEASUREMENTS": child_output(ties, "OUTPUT")},
               [("OUTPUT_FOLDER", "ADJUSTMENT", "Adjustment results")])
    oriented = {"MISSION": param("MISSION"), "CALIBRATION": child_output(adj, "OUTPUT_FOLDER"),
                "TRAJECTORIES": child_output(mech, "OUTPUT_FOLDER")}
    calibrated = dict(oriented, CHANNEL=param("CHANNEL"))
    step(model, "rectify", "threeline:rectify", "Rectified image", calibrated,
         [("OUTPUT", "RECTIFIED", "Rectified image")], x=-150)
    dtm = step(model, "dtm", "threeline:dtm", "DTM by dense matching", oriented,
               [("OUTPUT", "DTM", "DTM")], x=150)
    step(model, "ortho", "threeline:ortho", "Ortho image", dict(calibrated, DTM=child_output(dtm, "OUTPUT")),
         [("OUTPUT", "ORTHO", "Ortho image")], x=150)
    return model


def main():
    app = QgsApplication([], False)
    app.initQgis()
    import_threeline()
    from threeline.processing.provider import ThreeLineProvider
    QgsApplication.processingRegistry().addProvider(ThreeLineProvider())
    os.makedirs(MODELS, exist_ok=True)
    model = chain_model()
    path = os.path.join(MODELS, "threeline_chain.model3")
    if not model.toFile(path):
        sys.exit(f"{path}: not written")
    print(path)
    app.exitQgis()


if __name__ == "__main__":
    main()
