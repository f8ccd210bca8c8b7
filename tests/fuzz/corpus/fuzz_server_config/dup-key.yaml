tracker:
  theta_d: 0.3
  theta_d: 0.5
streams:
  - id: a
    uri: synthetic
