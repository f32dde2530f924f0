# evtr configuration (defaults: the paper's Table III)
log_level: info  # trace, debug, info, warn, error or off
# reading recordings
events:
  chunk_bytes: 1048576  # bytes read from a file at a time
  csv_width: 1280  # sensor width assumed for CSV input
  csv_height: 720  # sensor height assumed for CSV input
# event frames (paper III-A)
frames:
  binning: 4  # sensor pixels per frame pixel in each direction
  window: count  # count (the method) or time (the ablation)
  n_events: 100000  # N: events per count window
  stride_events: 1000  # M: events the count window advances by
  time_window_us: 33000  # duration of a time window
  time_stride_us: 1000  # stride of a time window
  values: zero_one  # zero_one ({0,1}) or signed ({-1,+1}) pixel values
# frame matching (paper III-C, III-E)
match:
  compress: 8  # C_k: columns summed per compressed column (1 = none)
  fov_deg: 70  # horizontal field of view of the lens, degrees
  subpixel: false  # angles from the parabolic sub-pixel offset
  method: fast  # fast, reference, concatenated or naive
