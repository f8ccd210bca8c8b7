object_detector:
  backend: auto
  min_score: 0.3
  nms_iou: 0.45
streams:
  - id: door
    uri: synthetic
    auto_targets:
      classes: [person, car, bicycle]
      every_frames: 5
      min_score: 0.6
      not_seen_s: 0.6
      max_targets: 8
      min_size: 8
      reacquire_s: 0
      zones: [[[0, 200], [640, 200], [640, 480], [0, 480]]]
      exclude_zones: [[[500, 0], [640, 0], [640, 480]]]
