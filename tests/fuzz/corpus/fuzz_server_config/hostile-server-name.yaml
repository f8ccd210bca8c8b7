server:
  name: "\e[2Jowned\nfake line"
  state_file: ../../../etc/passwd
streams:
  - id: cam
    uri: synthetic
    standby: true
