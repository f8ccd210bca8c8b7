streams:
  - id: a
    uri: /tmp/x.mp4
    targets:
      - box: [8906, 8957, 40, 40]
      - box: [-5, 1, 2, 3]
