# A UR5e (e-Series controller, 500 Hz) streamed joint by joint with servoJ, here the simulated
# controller. The host is the controller's address: `port: 192.168.0.10` or, as a URL,
# `driver: ur://192.168.0.10` (ports 30004/29999/30003 are fixed by the client).
# For the simulator, start one on a fixed loopback address and leave it running:
#     motionpath sim ur -- --host 127.0.0.5            (prints 127.0.0.5)
#     motionpath stream configs/robot-joints.yaml --device configs/devices/sim-ur5e.yaml
# or start it anywhere (`motionpath sim ur` prints the free 127.0.0.N it took) and pass
# that host with --port 127.0.0.N.
name: sim-ur5e
driver: ur
port: 127.0.0.5
settings:
  controller: e-series      # 500 Hz; cb3 for a CB3 (125 Hz). Checked against the controller
  lookahead_time: 0.1       # s (0.03..0.2): servoJ smoothing; the arm trails by about this
  gain: 300                 # 100..2000
  speed: 0.5                # servoJ speed / acceleration arguments (rad/s, rad/s^2)
  acceleration: 0.5
  stop_deceleration: 4.0    # rad/s^2: servoStop on Ctrl-C
  watchdog_hz: 10           # the controller stops the program after 100 ms without inputs
  max_data_age_s: 0.2       # no data for 200 ms: the link is silent, stop
  min_cycle_fraction: 0.25  # fewer packages than this share of the cycles due: slow controller
rate: 500                   # Hz, the controller's own rate
following_error: 10         # deg: with lookahead 0.1 s the arm trails ~6 deg at 60 deg/s
on_fault: hold              # a UR always holds: servoStop + stopScript (the brakes hold it)
on_end: hold
approach: {speed_fraction: 0.25, tolerance: 0.05, timeout_s: 20}   # moveJ to the first sample
axes:
  j1: {axis: base, unit: deg, limits: {position: [-360, 360], velocity: 180, acceleration: 800}}
  j2: {axis: shoulder, unit: deg, limits: {position: [-360, 360], velocity: 180, acceleration: 800}}
  j3: {axis: elbow, unit: deg, limits: {position: [-180, 180], velocity: 180, acceleration: 800}}
  j4: {axis: wrist1, unit: deg, limits: {position: [-360, 360], velocity: 180, acceleration: 800}}
  j5: {axis: wrist2, unit: deg, limits: {position: [-360, 360], velocity: 180, acceleration: 800}}
  j6: {axis: wrist3, unit: deg, limits: {position: [-360, 360], velocity: 180, acceleration: 800}}
