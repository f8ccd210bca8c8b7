streams:
  - id: a
    uri: synthetic
---
streams:
  - id: b
    uri: synthetic
