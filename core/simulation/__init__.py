"""Mission simulator (issue 3): true flights, IMU and GPS synthesis, scene rendering.

Motion: :mod:`.flight` (analytic true trajectories), :mod:`.imu` and
:mod:`.imu_errors` (strapdown IMU increments consistent with the trajectory in the
Earth-fixed frame, corrupted by the named grades of :mod:`..ins.imu_models`), :mod:`.gps` (antenna
phase centre), :mod:`.reference_integration` (independent check that the IMU
reproduces the flight). Imaging and mission assembly: :mod:`.scene`, :mod:`.texture`,
:mod:`.render`, :mod:`.targets`, :mod:`.measurements`, :mod:`.presets`,
:mod:`.simulate`.
"""
