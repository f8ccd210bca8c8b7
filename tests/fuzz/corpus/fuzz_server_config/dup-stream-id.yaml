streams:
  - id: a
    uri: synthetic
  - id: a
    uri: synthetic
