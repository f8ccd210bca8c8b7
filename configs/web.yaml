# motiontrack-web: the browser gateway. Every key is shown with its default.
#   build/web/motiontrack-web --config configs/web.yaml
# then open http://127.0.0.1:8080/
web:
  address: 127.0.0.1       # loopback unless told otherwise; any other address makes
                           # require_token true, and the gateway refuses to start without a token
  port: 8080               # 0: any free port (logged)
  token: ""                # control actions (add/remove targets) need "Authorization: Bearer <token>"
                           # when require_token is true; at least 16 characters
  require_token: false     # true: also on loopback
  static_root: ""          # the page's files; "": web/static of the source tree
  max_viewers: 64          # WebSocket clients at once; more are refused
  max_connections_per_address: 96  # requests and viewers one client address may have served at
                           # once; past it 503 (0: no limit, e.g. behind a proxy, where every
                           # browser has the proxy's address)
  viewer_queue: 64         # track messages waiting per viewer before the oldest are dropped
  command_timeout_s: 3.0   # a command with no reply this long answers 504
  status_interval_s: 1.0   # stream statuses pushed to viewers this often

dds:
  config: ""               # Cyclone DDS XML; "": CYCLONEDDS_URI, else the loopback-only
                           # cyclonedds-loopback.xml (the network is opt-in)
  domain: 0                # the servers' dds.domain
  security:                # DDS Security (docs/several-machines.md); off unless dir is given
    dir: ""                # the folder scripts/make-dds-security.sh made (relative: to this file)
    identity: gateway      # the gateway's certificate there (it may command: an operator)
