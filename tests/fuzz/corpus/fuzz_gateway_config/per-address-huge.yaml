web:
  max_connections_per_address: 99999999999999999999
  max_viewers: 1000
