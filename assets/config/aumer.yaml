# aumer configuration: the thesis rig (CONVENTIONS.md). Every key may be omitted; omitted keys take these
# built-in defaults. Unknown keys, wrong types and out-of-range values are errors naming the key and file.

camera:
  width: 320            # pixels (§7.2: 320 × 240, 8-bit gray)
  height: 240
  fx: 400.35            # focal length, pixels (Table 5.1 trial 1, halved for 320 × 240)
  fy: 400.35
  cx: 181.35            # principal point, pixels; pixel (0, 0) is the centre of the top-left pixel
  cy: 119.05
  distortion: [0, 0, 0, 0, 0]   # OpenCV order k1 k2 p1 p2 k3 (4 or 5 numbers)
  source: sim           # sim (rendered ceiling; sim:clean even light, sim:lab the thesis' lab) | v4l2:0
                        # | v4l2:/dev/video0 | file:recording.avi | file:folder/
                        # | mcap:run/session.mcap (replay a session log's images on the simulated robot);
                        # a relative path is relative to this file's folder
  rate_hz: 30           # the console's simulated camera and file playback frame rate; requested from a
                        # V4L2 camera (aumer sim has its own: --camera-rate, the thesis' 2 Hz)
  latency_s: 0.033      # sim: capture to delivery (aumer sim: --latency, 0.5 s); v4l2: transfer time
                        # assumed for the capture stamp
  exposure: -1          # v4l2 exposure in driver units; -1 keeps the driver's automatic exposure
  gain: -1              # v4l2 gain in driver units; -1 leaves it alone
  log_every: 1          # the session log keeps every Nth frame (/camera/image); 1: at the camera rate
  log_png: false        # log the frames as PNG (lossless, a replay sees the very frames) rather than JPEG

mount:
  position_m: [0.0, 0.0, 0.36]  # camera position in the vehicle frame (x right, y forward, z up), metres
  pan_deg: 0.0                  # counter-clockwise about z_r
  elevation_deg: 27.9           # optical axis above the horizontal, nominal; the estimator measures it
  roll_deg: 0.0                 # about the optical axis, positive clockwise seen from behind the camera (the
                                # scene turns counter-clockwise in the image); each degree wrong costs ~0.5°
                                # of heading and 32 mm: aumer estimate --measure-roll measures it (README)

scene:
  runner_spacing_m: 0.91        # distance between the two main ceiling runners
  ceiling_above_camera_m: 2.006 # nominal; a plausibility check, the estimate comes from the spacing
  ceiling_tolerance: 0.15       # accepted relative deviation of the measured ceiling distance
  max_runner_width_m: 0.04      # widest runner the estimator accepts (T-bars are 12–30 mm)
  cross_tee_spacing_m: 0.61     # cross tees along the runners (their period checks the ceiling distance); 0: none

estimator:
  method: default               # default (the team's) | thesis (Homography.m, C.3) | thesis-chapter (§6.5.1 binarisation)
  lookahead_m: 1.2              # hypothetical points this far ahead of the camera (§6.5.3)
  elevation_search_deg: 10.0    # vanishing-point search: ± this around mount.elevation_deg
  min_confidence: 0.5           # answers less supported than this (0–1) are no answer

motor_board:
  port: sim                     # sim (the firmware on a pseudo-terminal, simulated drive train) | /dev/ttyUSB0
  baud: 9600                    # 8N1 (PROTOCOL.md)
  check_mode: true              # CRC-checked frames both ways (off: 1 % byte errors let wrong speeds through)
  watchdog_s: 0.5               # the board stops the wheels when commands stop for this long; 0.05–5, and at least twice the engine's longest gap between commands (0.14 s at control.rate_hz 100)
  gains: aumer                  # PI gains: aumer (Kc 8, Ki 5) | thesis (the listing's, Kc 2, Ki 1) | [Kc, Ki], each 0–255, not both 0

vehicle:                        # the vehicle as the engine models it (Table 4.1); the simulated robot is built so
  wheel_radius_m: 0.088         # drive-wheel radius r
  half_wheelbase_m: 0.2064      # half the distance between the drive wheels, b
  max_wheel_speed_radps: 2.94   # steady wheel speed at 12 V under load (§4.3.4): the wheel commands' limit; at most the board's 3.16
control:                        # aumer sim and aumer sweep take these unless an option names another
  controller: spline            # spline (guarded Cardinal spline, §6.6) | pure-pursuit | thesis-spline (C.3)
  feedback: ekf                 # ekf (the filter: aumer's default) | vision (the last frame's pose, as the thesis steered)
  speed_mps: 0.23               # autonomous cruise speed (§7.3)
  tension_m: 1.524              # Cardinal-spline tangent length (the thesis' 60 in)
  lookahead_m: 1.2              # look-ahead distance along the desired line (48 in)
  lateral_target_m: 0.0         # desired lateral position, right of the centreline positive; within ±(1 m − half_wheelbase_m), the 2 m corridor
  rate_hz: 100                  # engine control steps per second
  manual_speed_mps: 0.2         # arrow-key driving speed
  manual_radius_m: 0.5          # arrow-key turning radius
  drive_lease_s: 0.5            # manual driving stops this long after the last key or gamepad event

live:
  open: false                   # console --foxglove PORT listens on localhost only; true: on every interface
