"""The layering of core/ (docs/ARCHITECTURE.md, "Layers"): no module imports from a
layer above its own, and core never imports qgis."""
import re
from pathlib import Path

CORE = Path(__file__).resolve().parents[2] / "core"
ORDER = ["errors", "progress", "parallel", "blas_threads", "linalg", "executor", "geodesy", "geometry", "io", "ins",
         "adjustment", "matching", "measurement", "products", "simulation", "workflows"]
RANK = {name: i for i, name in enumerate(ORDER)}
# measurement and products are one level
RANK["products"] = RANK["measurement"]
IMPORT = re.compile(r"^\s*from (\.+)([\w.]*) import", re.M)


def _layer(path):
    rel = path.relative_to(CORE).parts
    return rel[0] if len(rel) > 1 else rel[0][:-3]


def test_every_layer_is_known_and_imports_go_down():
    files = sorted(CORE.rglob("*.py"))
    assert len(files) > 60
    upward, unknown = [], set()
    for f in files:
        layer = _layer(f)
        if layer == "__init__":
            continue
        if layer not in RANK:
            unknown.add(layer)
            continue
        depth = len(f.relative_to(CORE).parts) - 1
        text = f.read_text(encoding="utf-8")
        assert not re.search(r"^\s*(from|import) qgis", text, re.M), f"{f} imports qgis"
        for dots, module in IMPORT.findall(text):
            if len(dots) - 1 < depth:
                continue                       # inside its own layer
            target = module.split(".")[0]
            if target in RANK and RANK[target] > RANK[layer]:
                upward.append(f"{f.relative_to(CORE)} -> {target}")
    assert not unknown, f"modules outside the documented layers: {sorted(unknown)}"
    assert not upward, upward
