streams:
  - id: a
    uri: synthetic
    targets:
      - box: [1e400, 2, 3, 4]
        label: "x\e[2J"
