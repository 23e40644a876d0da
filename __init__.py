"""ThreeLine QGIS plugin: airborne three-line pushbroom imagery + GPS/INS.

This module only provides ``classFactory``. The plugin class is imported lazily
inside it, so ``import threeline.core`` works without QGIS being importable.
"""


def classFactory(iface):  # noqa: N802 (QGIS API name)
    """Entry point called by QGIS (desktop and qgis_process; iface may be None)."""
    from .plugin.threeline_plugin import ThreeLinePlugin

    return ThreeLinePlugin(iface)
