,web:
 web:
  port: 1
  port: 2 port: 1
  port: 2
