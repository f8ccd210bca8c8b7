# MotionTrack server configuration: the built-in default.
#
# Runs anywhere with no files: one stream of the synthetic scene (several
# textured targets crossing a textured background under camera shake and
# pan, seeded, with known ground truth), paced at 25 fps like a camera,
# every target tracked from the first frame. The server exits when the
# scene ends (server.exit_when_done).
#
# Every key below is shown with its default; leave out what you do not
# change. An unknown key, a wrong type or an out-of-range value is refused
# at start with the file, line and key named. Check a file with
#   motiontrack-server --config FILE --check

server:
  log_interval_s: 5        # a status line per stream this often (0: off)
  exit_when_done: true     # exit once every stream has ended (recorded sources)
  name: ""                 # this server's name on the DDS domain (add-stream names the server
                           # meant; every reply says which answered); "": the host name
  state_file: ""           # cameras added and removed at runtime (add-stream, remove-stream),
                           # kept across a restart; "": next to this file (default.streams.yaml)

metrics:
  enabled: true
  address: 127.0.0.1       # Prometheus text at http://ADDRESS:PORT/metrics; loopback unless told
  port: 9464               # 0: any free port (the log says which)

dds:                       # tracks, masks, status and the control topic over DDS (Cyclone DDS)
  enabled: true
  config: ""               # a Cyclone DDS XML file; "": CYCLONEDDS_URI, else the loopback-only
                           # cyclonedds-loopback.xml next to this file (the network is opt-in)
  reliable_tracks: false   # Track/FrameTracks: best-effort keep-last (overlays want the freshest);
                           # true: reliable keep-last (nothing lost while the reader keeps up)
  track_history: 1         # keep-last depth of Track/FrameTracks writers
  deadline_s: 2.0          # a stream that publishes nothing this long misses its deadline
  liveliness_s: 2.0        # a server silent this long is reported not alive
  status_interval_s: 1.0   # StreamStatus republished this often (counters, fps)
  wait_for_readers_s: 0    # wait up to this long at start for a FrameTracks reader (a client
                           # started first then gets every frame of a file); 0: start at once
  domain: 0                # DDS domain id (0..232); clients and the web gateway use the same
  security:                # DDS Security (docs/several-machines.md); off unless dir is given
    dir: ""                # the folder scripts/make-dds-security.sh made (relative: to this file)
    identity: server       # this server's certificate there: DIR/server.cert.pem, .key.pem
  preview:                 # JPEG pictures for viewers (the web gateway), per stream, made only
                           # while some reader watches that stream (topic motiontrack/Preview/<id>)
    enabled: true
    max_width: 640         # downscaled to fit max_width x max_height, never upscaled
    max_height: 480
    quality: 70            # JPEG quality 1..100
    fps: 10                # at most this many pictures a second per stream

pipeline:
  workers: 0               # detection workers, one network each; 0: one per core
  queue_capacity: 2        # frames between two stages, per stream
  capture_queue: 8         # frames read ahead of the flow stage
  drop_policy: newest      # live sources when behind: newest (only the newest frame waits;
                           # lowest latency) | queue (up to capture_queue wait, in order)
  max_streams: 16
  max_targets_per_stream: 32
  max_targets: 256         # over all streams
  fail_after_faulty_frames: 25 # a stream whose every detection throws on this many frames in a
                           # row is failed and stopped alone (the others go on); 0: never
  opencv_threads: 1        # OpenCV's own threads (the pipeline is the parallelism); 0: OpenCV's choice

detector:
  kind: auto               # auto (nanotrack-v2 when its models are found, else ncc)
                           # | nanotrack-v2 | nanotrack-v3 | ncc (model-free)
  models: ""               # folder holding nanotrack-v2/ and nanotrack-v3/;
                           # "": MOTIONTRACK_MODELS, then the repository's models/
  backend: auto            # auto (XNNPACK, else OpenCV DNN) | xnnpack | opencv | opencl | cuda (cuda: a CUDA build of OpenCV)
  window_influence: -1     # NanoTrack post-processing; -1: the model's own value
  penalty_k: -1
  lr: -1

object_detector:           # YOLOX-nano (models/yolox-nano/), for streams with auto_targets only
  backend: auto            # auto (XNNPACK, else OpenCV DNN) | xnnpack | opencv
  min_score: 0.3           # a detection's score (objectness × class) at least this
  nms_iou: 0.45            # of two detections of one class overlapping more, the lower goes

tracker:
  variant: full            # baseline | asr | md | md+asr | mp | md+mp | mp+asr | full
  # decouple / predict / adaptive_region: switch MD / MP / ASR one by one (override variant)
  reference_interval: 3    # n: a new reference frame every n frames
  theta_d: 0.35            # θd: Kalman update only above this detector confidence
  theta_v: 4.0             # θv: speed (px per frame) at which the search scale k = 2
  region_sigmas: 0.0       # the search window covers this many σ of the predicted centre
  min_window_scale: 0.0    # the window is never narrower than this × the detector's own
  max_crop_growth: 1.0     # ASR may widen the crop up to this × the standard crop
  mix_static: true         # mix the Kalman prediction with "still in image/world" hypotheses
  mix_memory: 0.3          # weight of the newest error in those hypotheses' running means
  mix_power: 1.0           # hypothesis weight 1/error^power (1: inverse variance; larger: lean on the best)
  predict_scale: false     # with MP, the size prior from a filter of the side and its growth rate
  scale_alpha: 0.5         # that filter's side gain
  scale_beta: 0.1          # and its growth-rate gain
  max_growth: 0.3          # growth rate bound (log side per frame)
  predict_size: false      # size prior from the Kalman state (true) or the last output (false)
  avoid_other_targets: false # discount candidates inside other targets' predictions
  second_search: false     # where the planned search strays from the last output, the plain one runs too
  second_search_gap: 0.25  # ... beyond this many target sides
  second_search_overlap: 0.5 # its answer replaces the planned one only below this overlap, with a higher score
  predict_min_shift: 0.25  # the search follows the prediction only beyond this many target sides
  lost_and_found: true     # a coasting target is searched for wider, then across the frame
  lost_crop_growth: 2.0    # the wider search's crop, x the standard one
  lost_scan_after: 5       # frames of coasting before the frame is scanned
  lost_scan_tiles: 2       # standard crops of the frame scanned per frame, in turn
  reacquire_score: 0.8     # a target found by those searches must score above this
  output_posterior: false  # output the Kalman posterior instead of the detection
  lost_after: 50           # frames of coasting before a track is lost (then removed)
  merge_overlap: 0.8       # two tracks whose outputs overlap this much ...
  merge_after: 10          # ... for this many frames: the younger is lost (0: never)
  kalman:                  # noise, relative to the target's scale
    q_accel: 0.10          # process: white acceleration, std per frame²
    q_size: 0.02           # process: random walk of w and h, std per frame
    r_pos: 0.02            # measurement: centre std
    r_size: 0.01           # measurement: size std
    init_vel: 0.10         # initial velocity std per frame
    velocity_damping: 1.0  # velocity kept per frame (1: constant velocity)
  camera_motion:
    work_width: 256        # frames are downscaled to this width for the fit
    use_features: true     # ORB matches
    use_flow: true         # LK flow vectors
    orb_features: 100
    orb_levels: 1          # ORB pyramid levels (2: twice the cost, no better tracking)
    match_ratio: 0.8       # Lowe's ratio test
    flow_corners: 100
    flow_levels: 3
    corner_level: 0        # pyramid level of the reference's corners (1: half size, cheaper)
    ransac_threshold: 1.5  # reprojection error, work pixels
    lo_ransac: false       # true: LO-RANSAC (more precise H, more failures); false: RHO
    refit_rounds: 1        # refits of H on the flow vectors its refit explains (precision only)
    min_correspondences: 16 # fewer: decoupling not applied to the frame
    max_outlier_ratio: 0.5 # more rejected: not applied (the last H stands)
    box_margin: 0.3        # target boxes (grown by this) are not background
    static_ratio: 0.0      # identity chosen when it explains this share of the inliers (0: never)
    features_on_demand: false # true: ORB only on frames LK alone cannot fit (cheaper, more failures)
    exact_area: false      # true: one INTER_AREA downscale (slower); false: 2x halvings + bilinear

streams:
  - id: synthetic
    uri: synthetic         # a path (file or image folder, relative to this file), rtsp://...,
                           # /dev/videoN, or synthetic
    kind: auto             # auto (from the uri) | file | rtsp | v4l2 | folder | synthetic
    realtime: true         # pace recorded sources at fps (they then drop like live ones);
                           # default true for synthetic, false for files and folders
    fps: 0                 # frames per second; 0: the source's own (folders, synthetic: 25)
    loop: false            # recorded sources: start again at the end
    rtsp_transport: tcp    # tcp | udp
    open_timeout_s: 5      # live sources
    read_timeout_s: 3      # a live read stalled this long is a loss
    masks: false           # per-target masks (segmented inside the box), published RLE-encoded
    mask_method: colour    # colour (about 1 ms a target) | grabcut (tens of ms a target)
    standby: false         # true: this server is the stream's standby: it follows the primary's
                           # tracks and opens the camera only when the primary is lost
    reconnect:             # after a loss: delays initial_s × factor^attempt, up to max_s, ± jitter
      initial_s: 0.5
      max_s: 10
      factor: 2
      jitter: 0.3
      max_attempts: 0      # 0: for ever; otherwise the stream fails after this many
    synthetic:
      width: 640
      height: 480
      targets: 3
      frames: 250
      seed: 7
      shake_px: 6.0
      pan_px: 2.0
      target_speed: 5.0
      track_targets: true  # track every scene target from the first frame
                           # (default: true unless the entry gives targets)
    # targets:             # initial targets (added on the first frame)
    #   - box: [x, y, w, h]
    #     label: person
    # auto_targets:        # the section turns them on: the object detector starts tracks itself
    #   enabled: true
    #   classes: [person]  # names from models/yolox-nano/coco.names; the class is the label
    #   every_frames: 5    # the detector's cadence (and at once after a track is lost)
    #   min_score: 0.6     # an uncovered detection of at least this starts a track
    #   not_seen_s: 0.6    # unconfirmed this long, while others of its class are seen: "not seen"
    #   max_targets: 64    # within pipeline.max_targets_per_stream
    #   min_size: 8        # px; smaller detections start nothing
    #   reacquire_s: 0     # > 0: an ended track may be found again by its appearance this long
    #   zones: []          # polygons [[x, y], ...] where tracks may start (by the box's bottom
    #                      # middle); empty: anywhere
    #   exclude_zones: []  # polygons where they may not
