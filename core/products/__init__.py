"""Products of an oriented mission: rectified images, intersected points, DTM, ortho images."""
