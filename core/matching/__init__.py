"""Automatic tie points and signalized-point detection (reference paper, section 3.2).

Pipeline: Förstner interest points on a grid of cells in the reference (nadir)
channel -> prediction of their position in the other channels and strips by direct
georeferencing -> NCC in patches resampled by the predicted local geometry ->
least-squares matching -> consistency checks -> multi-ray tie points.
"""
