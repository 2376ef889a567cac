# SCARAB boat process configuration (`scarab boat --config boat.yaml`), as
# deploy/install.sh installs it in /etc/scarab/boat.yaml.
#
# SAFE AS INSTALLED: mission idle, so the service changes no mode, arms nothing
# and drives nothing until the crew chooses a mission below. The lines marked
# "installed:" differ from the code's default on purpose; every other line shows
# the default. Every key is described in docs/boat-process.md.
# Units: metres, seconds, m/s, radians. Unknown keys are errors (typos).

boat_id: 1                     # this boat's number, 1..255: its MAVLink system id
name: boat1                    # used in status lines (default boat<id>)

autopilot:
  # udpout:HOST:PORT = send first, take replies (the emulator, mavlink-router server);
  # udpin:HOST:PORT = listen, reply to the last sender. Default: 14550 + 10*(boat_id-1).
  url: udpout:127.0.0.1:14550
  system_id: 1                 # autopilot's MAVLink system id (default: boat_id; SYSID_THISMAV)
  component_id: 1              # autopilot's component id (1 = MAV_COMP_ID_AUTOPILOT1)
  heartbeat_timeout_s: 3.0     # wall seconds without HEARTBEAT -> "autopilot link lost"
  stream_rate_hz: 20           # ATTITUDE, LOCAL_POSITION_NED, GLOBAL_POSITION_INT, RAW_IMU, SERVO_OUTPUT_RAW
  # installed: false (default true). true: the process selects MANUAL (steer_throttle)
  # or GUIDED (guided) itself; false: a person selects it (RC mode switch, ground station)
  manage_mode: false
  # installed: false (default true). Arming is a choice the crew writes here: true makes
  # the process ARM the autopilot itself once it is in that mode (logged at start)
  auto_arm: false
  retry_initial_s: 1.0         # first retry of a refused/unanswered mode or arm request
  retry_max_s: 8.0             # retries back off (doubling) up to this
  timesync_period_s: 1.0       # TIMESYNC requests: the link's round trip (0: none)
  link_failsafe_s: 6.5         # FS_GCS_TIMEOUT + FS_TIMEOUT: a failsafe on a link this slow is the link's doing
  reclaim_round_trip_s: 1.0    # ...and the mode is claimed back once the round trip is under this

# steer_throttle: our heading/speed controllers -> RC_CHANNELS_OVERRIDE (autopilot in MANUAL;
#                 the autopilot's SYSID_MYGCS must equal boat_id, see firmware_params/)
# guided:         velocity targets SET_POSITION_TARGET_LOCAL_NED (autopilot in GUIDED)
output_mode: steer_throttle

control:
  period_s: 0.1                # control tick, on the autopilot's clock (whole milliseconds)
  stale_after_s: 1.0           # own state older than this -> neutral command
  heading:                     # steering = kp*e + ki*integral(e) - kd*yaw_rate, e wrapped to +-pi
    kp: 1.2                    # steering per rad of heading error
    ki: 0.05                   # steering per rad*s
    kd: 0.6                    # steering per rad/s of yaw rate (rate feedback from the IMU)
    integral_limit: 0.3        # cap of the integral term (steering units)
    integral_zone_rad: 0.35    # integrate only while |error| < this (20 deg): turns are not disturbances
    output_limit: 1.0          # |steering| <= this (1 = full lock)
  speed:                       # throttle = ff(speed_cmd) + kp*e + ki*integral(e)
    kp: 0.4                    # throttle per m/s of speed error
    ki: 0.1                    # throttle per m
    integral_limit: 0.3        # cap of the integral term (throttle units)
    feedforward:               # [speed_mps, throttle] measured in calm water, speeds increasing
      - [0.0, 0.0]
      - [2.0, 0.6]
    throttle_min: 0.0          # -1..1; below 0 allows reverse thrust for braking
    throttle_max: 1.0
  rc:                          # steer_throttle only: how commands become RC PWM
    steering_channel: 1        # RCMAP_ROLL
    throttle_channel: 3        # RCMAP_THROTTLE
    pwm_center_us: 1500
    pwm_half_range_us: 400     # full command = centre +- this (1100..1900 us)
    steering_reversed: false
    # ArduPilot's default PILOT_STEER_TYPE 0 mirrors steering while the throttle is
    # negative (MANUAL): we then send it mirrored so + always turns to starboard.
    # false for PILOT_STEER_TYPE 3 (never mirrored).
    steering_flips_in_reverse: true
  thrusters:                   # formation (open-loop throttle): keep a turn's net thrust
    skid_steer: true           # two thrusters, mixed as throttle +- steering (SERVOn_FUNCTION 73/74)
    thrust_exponent: 2.0       # thrust ~ |command|^2 (propeller); 1 for linearised thrust
    reverse_thrust_ratio: 0.76 # full reverse / full forward thrust (T200 ~1/1.3; the sim's bay 19/25 N)

mission:
  # installed: idle (default waypoints): the process runs, logs and reports, and leaves
  # the boat alone (no mode change, no arming, RC channels left to the radio).
  # Choose one of the missions below instead (idle | waypoints | formation | dock | heading).
  type: idle
  # Waypoints (the autopilot's position estimate: needs GPS or ExternalNav):
  # type: waypoints
  # waypoints_ned_m:           # [north_m, east_m] in the autopilot's local NED frame (EKF origin)
  #   - [0.0, 0.0]
  #   - [200.0, 0.0]
  # speed_mps: 1.5             # speed over ground along the path
  # start_from_current_position: true   # first leg: from where the boat is to the first waypoint
  # guidance:                  # integral line-of-sight (ILOS)
  #   lookahead_m: 6.0         # LOS lookahead; ~3-5 boat lengths; shorter = tighter but twitchier
  #   acceptance_radius_m: 3.0 # waypoint reached inside this radius (or when passed abeam)
  #   integral_gain: 0.4       # ILOS sigma; 0 = plain LOS (stands off the line in a cross current)
  #   integral_limit_m: 4.0    # cap of sigma*y_int: crab up to atan(4/6) = 34 deg
  # at_end: hold               # hold: come back if drifted out of the radius; stop: neutral, drift
  # hold_speed_mps: 0.5        # speed used to return to the last waypoint when holding
  # resume_cross_track_m: 10    # alongside a leg this close at start (a restart): follow it on from there
  # A heading run (a field check of the heading loop and the speed map, no GPS):
  # type: heading
  # heading_deg: 90.0          # required
  # speed_mps: 0.5
  # duration_s: 30.0
  # A formation instead (needs output_mode steer_throttle; no GPS used):
  # type: formation
  # formation:
  #   gains_file: raft-2x3.gains.json   # `scarab formation design raft-2x3` (required)
  #   control:                          # optional overrides of the control law's ControlParams
  #     max_speed_mps: 1.5
  # A dock instead (needs output_mode steer_throttle; docs/docking.md): find the docking
  # cube, go to a point in its frame, hold it against the current.
  # type: dock
  # standoff_cube_m: [5.0, 0.0]       # x out of tag 0's face, y to its right (required)
  # cube: {north_m: 0.0, east_m: 0.0, heading_deg: 180.0, height_m: 0.0}   # required
  # hold_s: 60.0                      # complete after this long in hold
  # localised_sigma_m: 1.0            # EKF 1-sigma to leave the search / reacquire
  # lost_sigma_m: 2.0                 # ... and to go back to reacquire
  # max_turn_rate_radps: 0.4          # heading commands slewed at this rate
  # use_current_estimate: false       # subtract the EKF's current (off: the hold integral learns it)
  # search: {yaw_rate_radps: 0.25}    # turn in place until the first fix (+ = starboard)
  # approach: {speed_mps: 1.0, slow_radius_m: 2.5}
  # hold: {enter_radius_m: 2.5, exit_radius_m: 6.0, kp_per_s: 0.4, ki_per_s2: 0.04,
  #        integral_limit_mps: 1.0, integral_radius_m: 1.5, max_speed_mps: 0.6,
  #        min_water_speed_mps: 0.04, max_deviation_rad: 1.05}

# The camera pipeline (dock; a formation fed camera frames). Every key optional; the
# dock's cube pose comes from mission.cube. docs/perception.md.
# vision:
#   detector: {kind: apriltag3, quad_decimate: 1.0, nthreads: 1}
#   fix: {method: auto, far_range_m: 60.0, compass_sd_rad: 0.01745}

# The own-state EKF and the paper's EWMA baseline (dock only). Fields of
# onboard/estimation/config.py EkfConfig / EwmaConfig, nested; docs/estimation.md.
# estimation:
#   ekf:
#     process: {yaw_accel_noise_radps2_per_rthz: 0.10}
#     gps: {position_sigma_m: 0.7, bias_sigma_m: 1.3, bias_time_constant_s: 60.0}
#     gates: {probability: {cube_pose: 0.999}}
#   ewma: {buffer_length: 10, alpha: 0.3, max_age_s: 1.0}
#   gps_only_baseline: true          # also run the EKF on IMU + GPS alone (logged)

# The boat's own cameras (formation and dock), one entry per mounted camera; with
# them no perception stream is opened. docs/field-camera.md, onboard/perception/camera_config.py.
# cameras:
#   - name: front
#     source: v4l2:///dev/v4l/by-id/usb-CAMERA-video-index0   # or gst:PIPELINE, rtsp://..., file:PATH
#     calibration: front.yaml     # OpenCV FileStorage or ROS camera_info (required; relative: to this file)
#     width_px: 1280              # asked of a V4L2 device (default: the calibration's size)
#     height_px: 720
#     rate_hz: 10                 # asked of a V4L2 device; a folder of images' frame rate
#     pixel_format: MJPG          # V4L2 FOURCC
#     mount: {x_m: 0.55, y_m: 0.0, z_m: -0.4, yaw_deg: 0.0, pitch_deg: 0.0, roll_deg: 0.0}   # body frame
#     latency_ms: 0               # exposure to the read returning (live sources)
#     playback: realtime          # file sources: realtime (its own rate) or clock (the autopilot's)
#     start_ms: 0                 # file + clock: autopilot time of the first frame

perception:                    # the perception stream (formation and dock missions)
  # tcp:HOST:PORT; default tcp:127.0.0.1:<autopilot port + 1> (the simulator serves boat i's
  # stream on 14551 + 10*(boat_id-1); on a boat, the camera service)
  url: tcp:127.0.0.1:14551
  max_age_s: 0.5               # neighbour records older than this are not used
  startup_wait_s: 5.0          # wait (wall s) for the stream before the first heartbeat

log:
  # JSON lines, appended; `--log FILE` overrides. Placeholders: {boat_id}, {start} (local
  # start time YYYYmmdd-HHMMSS, one file per run). Default scarab-boat<id>.jsonl.
  path: scarab-boat1.jsonl
  flush_interval_s: 1.0        # at most 1 s of log lost on a crash
  tlog: true                   # raw MAVLink of the link beside it (same name, .tlog; MAVExplorer)
  keep_days: 30.0              # at start, earlier runs' logs older than this are deleted (0: keep)
  keep_total_mb: 2000.0        # ... and the oldest ones past this total (0: no limit)

preflight:                     # what `scarab preflight --config` checks (docs/operator-guide.md)
  # installed: the boat's field parameters (default: none, not checked), relative to this
  # file's folder; install.sh writes it with `scarab params render --boat-id N`
  params_file: autopilot.parm
  sample_s: 3.0                # seconds to watch the link rate and the cameras
  min_battery_v: 0.0           # 0: any voltage the autopilot reports
  min_battery_pct: 30.0        # when the autopilot reports a remaining charge
  min_free_mb: 500.0           # free space where the logs go
  max_clock_offset_s: 5.0      # boat clock against the autopilot's UTC (GPS time)
  cameras: {}                  # name: frames per second each must deliver; {}: whatever comes

on_exit: neutral               # neutral: send sticks-centred / zero velocity; hold_mode: also ask for HOLD
# installed: hold_disarm (default continue). When the mission announces its end:
# continue = as the mission does (hold at the last waypoint, keep the stand-off, stop);
# hold = ask the autopilot for HOLD and let go; hold_disarm = HOLD, then disarm.
mission_end: hold_disarm
