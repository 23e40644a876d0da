"""Raster products of oriented strips: rectified images (rectify), later DTM, ortho, mosaic."""
