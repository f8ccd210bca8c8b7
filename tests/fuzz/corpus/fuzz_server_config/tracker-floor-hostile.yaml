tracker:
  predict_min_shift: -1e308
  second_search: yes-please
  second_search_gap: .inf
  second_search_overlap: 2
  lost_and_found: 1
  lost_crop_growth: 0
  lost_scan_after: .nan
  lost_scan_tiles: 99999999999
  reacquire_score: -0.5
  merge_overlap: 1.0000001
  merge_after: -1
streams:
  - id: cam
    uri: "/tmp/x.mp4\n\e[2J[error] forged"
