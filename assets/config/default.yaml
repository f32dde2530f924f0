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
  subpixel: true  # angles from the parabolic sub-pixel offset
  method: fast  # fast, reference, concatenated or naive
# teach node spacing (paper III-B)
teach:
  delta_d_m: 0.2  # Delta_d: a node after moving this far, m
  delta_alpha_deg: 15  # Delta_alpha: or after turning this far, degrees
# repeat localiser (paper III-C, docs/repeat.md)
repeat:
  search_half_width: 4  # s: nodes matched on either side of the goal
  g_theta: 0.006  # lateral gain per correction (paper); applied as g_theta * paper_rate_hz per second
  g_rho: 0.01  # along-path gain per correction (paper); applied as g_rho * paper_rate_hz per second
  paper_rate_hz: 300  # correction rate the paper's gains belong to
  max_correction_dt_s: 0.1  # longest time one correction integrates over, s
  lookahead_fraction: 0.65  # a goal is reached within this times Delta_d
  goal_heading_tolerance_deg: 5  # and with the heading within this, degrees
  turning_tolerance_m: 0.1  # turning and final goals are reached within this, m
  camera_x_m: 0.2  # camera position on the base, forwards, m
  camera_y_m: 0  # camera position on the base, to the left, m
  min_score: 0.1  # no correction below this best normalised score
  threshold_on: peak  # score (normalised), raw (rho, as the paper), relative (score / best score in the window) or peak (best node; rho_bar = its margin over the window mean): what rho_bar applies to
  rho_bar: 0.02  # along-path noise threshold (Eq. 8)
  global_min_score: 0.3  # global localisation refuses to start below this best score
  relocalise_half_width: 20  # nodes searched either side when resuming from lost
  lost_score: 0.08  # below this best score the robot may be lost ...
  lost_distance_m: 1  # ... once it has travelled this far, m
  min_correction_speed_mps: 0.1  # below this speed corrections integrate proportionally less time, m/s (our addition)
  turn_correction: false  # at turning goals correct the goal heading from the goal node's offset (our addition)
  driven_past: true  # a goal the base drove past counts as reached, whatever the heading (our addition)
# localiser of the NCC baselines (Dall'Osto et al.)
baseline:
  search_half_width: 5  # sr: nodes searched either side of the goal (their launch files: 3)
  k_theta_per_image: 0.03  # K_theta: lateral gain per conventional image
  k_rho_per_image: 0.01  # K_p: along-path gain per conventional image
  min_score: 0.1  # no correction below this NCC
  rho_bar: 0.1  # along-path NCC threshold
  global_min_score: 0.3  # global localisation refuses below this NCC
  lost_score: 0.05  # below this best NCC the robot may be lost (our addition)
  lookahead_m: 0.6  # the controller drives to the virtual waypoint this far ahead of a goal, reached within this of it, m
  goal_heading_tolerance_deg: 5  # and with the heading within this, degrees
# global localisation at the start and after lost, every method (docs/repeat.md, Starting)
localise:
  start_radius_m: 3  # at-start and near starts: hypotheses within this of the node, m, along the route (and in space on closed routes)
  speed_mps: 0.15  # creep speed while localising (event methods), m/s
  min_creep_m: 0.3  # creep at least this far before deciding (event methods), m
  max_creep_m: 15  # creep at most this far while the hypotheses do not separate, then refuse (event methods), m
  step_m: 0.02  # score one frame per this much creeping, m
  turn_test: true  # where the creep must stop at an in-place turn of a hypothesis still in the running, turn in place as it does and let the frames confirm or refute it (event methods)
  turn_radps: 0.3  # turn rate of that test, rad/s
  margin: 0.02  # the best hypothesis must beat every rival by this mean score (at-start, near, relocalising)
  anywhere_margin: 0.04  # ... by this when it starts anywhere, until it has crept anywhere_margin_m (the whole route: more rivals, a high one by chance over few frames)
  anywhere_margin_m: 1  # see anywhere_margin, m
  anywhere_late_margin: 0.025  # ... and by this after that (the rivals left are the route's look-alikes: docs/results.md)
  exclusion_nodes: 3  # hypotheses this close to the best along the route are not its rivals, nodes
  rival_distance_m: 1  # nor are those that put the robot this close to the best's place, m ...
  rival_heading_deg: 45  # ... heading within this of it, degrees
  gray_timeout_s: 2  # the NCC baselines (which do not creep) refuse after this long, s
# controllers
control:
  controller: smc  # smc (Nourizadeh, the paper's) or polar (Dall'Osto)
  speed_mps: 0.5  # repeat speed, m/s (the paper: 0.3-1.7)
  # what the controllers may command
  limits:
    v_max_mps: 2.5  # |v| limit, m/s
    w_max_radps: 2.5  # |w| limit, rad/s
    a_max_mps2: 1  # |dv/dt| limit, m/s^2
    alpha_max_radps2: 3  # |dw/dt| limit, rad/s^2
  brake_for_stops: true  # cap the speed to what stops the base at the next turning goal or the end (our addition)
  # polar drive-to-pose controller (Dall'Osto et al.)
  polar:
    k_rho: 0.5  # v = k_rho * distance
    k_alpha: 5  # w gain on the bearing of the goal
    k_beta: -3  # w gain on the goal heading seen along the bearing (negative)
    turn_radius_m: 0.1  # closer than this: turn on the spot, m
    k_turn: 7  # w = k_turn * heading error when turning on the spot
    min_w_radps: 0.15  # slowest turn on the spot, rad/s
    max_w_radps: 0.93  # fastest turn (their max_w; the base's limits.w_max_radps applies too), rad/s
    max_v_mps: 2.5  # their max_v: the repeat speed is capped to it (the base's limits.v_max_mps applies too), m/s
  # sliding mode controller (Nourizadeh et al.; Jackal values)
  smc:
    c1: 0.26038  # identified dynamics: dv/dt = (c3 w^2 - c4 v + v_r) / c1
    c2: 0.25095  # dw/dt = (-c5 v w - c6 w + w_r) / c2
    c3: -0.00049969  # see c1
    c4: 0.99646  # see c1
    c5: 0.002629  # see c2
    c6: 1.0768  # see c2
    uncertainty: 0  # relative bound on c1..c6 for the robust terms
    x0_m: 0.05  # instantaneous centre of rotation, x in the base frame, m
    x0_min_m: -0.12  # lower bound of x0 (negative), m
    x0_max_m: 0.15  # upper bound of x0, m
    lambda1: 1.2  # surface s1 constant
    lambda2: 2.6  # surface s2 constant
    k1: 6.5  # robustness gain of v
    k2: 9.5  # robustness gain of w
    phi1: 3.5  # boundary layer of sat(s1 / phi1)
    phi2: 2.5  # boundary layer of sat(s2 / phi2)
    turn_radius_m: 0.1  # within this of a stop goal turn on the spot (our addition), m
    k_turn: 7  # w = k_turn * heading error when turning on the spot
    max_v_mps: 0  # output saturation of |v|, 0 none (their threshold_vx 0.4; limits.v_max_mps applies too), m/s
    max_w_radps: 0  # output saturation of |w|, 0 none (their threshold_omega 0.9425; limits.w_max_radps applies too), rad/s
# the Scout Mini base over CAN (--base scout:IFACE, scout-fake; docs/hardware.md)
scout:
  link_timeout_s: 0.2  # no 0x221 feedback for this long: the base link is lost (fault), s
  command_timeout_s: 0.25  # the TX loop sends zero this long after the last new command, s
  tx_period_s: 0.02  # the TX loop resends the newest command this often, s
  detect_timeout_s: 3  # how long to listen for the robot's protocol when opening, s
  odometry: motion_state  # motion_state (integrate 0x221) or wheels (0x311 wheel distances over b_eff_m)
  b_eff_m: 0.6  # effective track of wheel-distance odometry, m (calibrate by spinning in place)
  max_linear_mps: 2.5  # every 0x111 is clamped to this |v|, m/s (V2 firmware clamps nothing)
  max_angular_radps: 2.5  # every 0x111 is clamped to this |w|, rad/s
# the EVK4 through OpenEB (--source evk4[:SERIAL]; docs/hardware.md)
camera:
  bias_diff_on: 40  # ON contrast threshold, offset from the factory default (IMX636 -150..200; the paper: 40)
  bias_diff_off: 40  # OFF contrast threshold (-150..200; the paper: 40)
  bias_fo: -35  # pixel low-pass filter (-150..200; the paper: -35)
  bias_hpf: 0  # high-pass filter (0..255; the paper: 0)
  bias_refr: 0  # refractory period (-50..255; the paper: 0)
  bias_file:   # a Metavision .bias file whose values replace the biases above (empty: none)
  roi_x: 0  # region of interest: left column, sensor pixels
  roi_y: 0  # region of interest: top row
  roi_width: 0  # region of interest: width (0 with roi_height 0: the whole sensor)
  roi_height: 0  # region of interest: height
  erc_mev_s: 0  # event rate control: the camera sheds events above this rate, Mev/s (0: off)
