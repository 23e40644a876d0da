"""Aerotriangulation with system calibration (reference paper section 3, docs/formats.md, section 3).

Modules: observations (the clean problem description), parameters (unknowns and their
status), models (attitude correction models), jacobians (eq. 3 residuals and analytic
partials), bundle (Gauss-Newton / Levenberg-Marquardt with the Schur complement),
quality (sigma0, covariances, check points, reliability, blunders), loop (mechanization
and adjustment repeated), outputs / report (documented adjustment results).
"""
