id: cam5
uri: rtsp://127.0.0.1:8554/cam
reconnect:
  max_s: 10
targets:
  - box: [10, 10, 40, 40]
    label: person
