"""QGIS desktop integration (menu, toolbar, provider registration)."""
