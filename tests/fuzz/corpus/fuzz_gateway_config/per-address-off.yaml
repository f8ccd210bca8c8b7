web:
  max_connections_per_address: 0
