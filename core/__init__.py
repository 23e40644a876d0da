"""ThreeLine core: plain-Python photogrammetry for three-line pushbroom cameras.

Never imports qgis. Angles are radians, lengths metres (focal plane: mm), time GPS s.
"""
