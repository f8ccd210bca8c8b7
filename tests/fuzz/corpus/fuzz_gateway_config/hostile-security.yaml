dds:
  security:
    dir: "\x1b[2J"
    identity: ""
