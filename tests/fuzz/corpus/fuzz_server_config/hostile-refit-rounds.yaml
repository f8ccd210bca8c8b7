tracker:
  camera_motion:
    refit_rounds: 1e3
streams:
  - id: cam
    uri: synthetic
