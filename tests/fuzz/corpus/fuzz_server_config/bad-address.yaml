metrics:
  address: 999.1.1.1
streams:
  - id: a
    uri: synthetic
