# The live demo (scripts/web-demo.sh): the synthetic scene, looping until
# stopped, with masks, for watching in the browser through motiontrack-web.
# Every key not given here takes the default documented in default.yaml.
server:
  exit_when_done: false
streams:
  - id: synthetic
    uri: synthetic
    realtime: true
    loop: true
    masks: true
    synthetic:
      frames: 1000
      track_targets: true
