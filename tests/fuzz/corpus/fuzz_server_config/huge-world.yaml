streams:
  - id: a
    uri: synthetic
    synthetic:
      pan_px: 900
      frames: 100000
