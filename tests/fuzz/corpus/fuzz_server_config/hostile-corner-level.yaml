tracker:
  camera_motion:
    corner_level: 18446744073709551617
    orb_levels: -0
    flow_levels: 0x3
streams:
  - id: cam
    uri: synthetic
