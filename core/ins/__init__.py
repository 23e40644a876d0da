"""GPS/INS integration (issue 4, paper sections 2.2 and 3.1): e-frame strapdown
mechanization, alignment, the paper's GPS reset scheme and an error-state Kalman filter
with Rauch-Tung-Striebel smoothing."""
