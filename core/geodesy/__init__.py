"""Geodesy: WGS84 ellipsoid, normal gravity, the local tangent frame m, mission CRS."""
