removed:
  - "cam1"
added:
  - "id: \"cam 2\"\nuri: \"synthetic\"\n"
  - "id: cam4\nuri: synthetic\nrealtime: true\nsynthetic:\n  frames: 50\n"
