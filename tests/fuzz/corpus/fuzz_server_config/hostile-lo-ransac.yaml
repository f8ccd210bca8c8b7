tracker:
  camera_motion:
    lo_ransac: [true, {yes: 1}]
streams:
  - id: cam
    uri: synthetic
