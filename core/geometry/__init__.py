"""The geometry layer shared by every stage (docs/ARCHITECTURE.md).

Rotations, camera, line times, trajectory, calibration, attitude models, the pushbroom
sensor model, terrain and image <-> ground projection. It depends only on
``core/geodesy``; I/O, INS, adjustment, matching and the products build on it.
"""
