web:
  address: 999.1.1.1
  port: 99999
