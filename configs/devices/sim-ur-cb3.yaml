# A UR5 on a CB3 controller (125 Hz), streamed joint by joint with servoJ; here the simulated
# controller started as CB3 3.15:
#     motionpath sim ur -- --version 3.15 --host 127.0.0.6
#     motionpath stream configs/robot-joints.yaml --device configs/devices/sim-ur-cb3.yaml
# (or pass the host `motionpath sim ur -- --version 3.15` printed with --port).
name: sim-ur-cb3
driver: ur
port: 127.0.0.6
settings:
  controller: cb3           # 125 Hz; checked against the controller's own timestamps
  lookahead_time: 0.1
  gain: 300
  stop_deceleration: 4.0    # rad/s^2: servoStop on Ctrl-C
  watchdog_hz: 10           # the controller stops the program after 100 ms without inputs
rate: 125                   # Hz: the CB3's rate (servoJ time 8 ms)
following_error: 10         # deg
approach: {speed_fraction: 0.25, tolerance: 0.05, timeout_s: 20}
axes:
  j1: {axis: base, unit: deg, limits: {position: [-360, 360], velocity: 180, acceleration: 800}}
  j2: {axis: shoulder, unit: deg, limits: {position: [-360, 360], velocity: 180, acceleration: 800}}
  j3: {axis: elbow, unit: deg, limits: {position: [-180, 180], velocity: 180, acceleration: 800}}
  j4: {axis: wrist1, unit: deg, limits: {position: [-360, 360], velocity: 180, acceleration: 800}}
  j5: {axis: wrist2, unit: deg, limits: {position: [-360, 360], velocity: 180, acceleration: 800}}
  j6: {axis: wrist3, unit: deg, limits: {position: [-360, 360], velocity: 180, acceleration: 800}}
