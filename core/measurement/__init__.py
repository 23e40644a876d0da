"""Interactive measurement: the measurement store, the linked-view transfer through the
sensor model and the sub-pixel refinement behind the desktop's measurement dock."""
