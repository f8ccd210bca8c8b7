dds:
  security:
    dir: ../../../../etc
    identity: ../../passwd
pipeline:
  fail_after_faulty_frames: -1e300
streams:
  - id: s
    uri: synthetic
