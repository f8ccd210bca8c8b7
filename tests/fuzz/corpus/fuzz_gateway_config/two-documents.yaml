web:
  port: 1
---
web:
  port: 2
