streams:
  - id: a
    uri: ""
