# The simulated UR5e (e-Series, 500 Hz) streamed as a TCP pose with servoL, the orientation
# given as a unit quaternion: axes x, y, z (m or mm) and qx, qy, qz, qw (no unit, scalar last),
# here a rotation group's `output: quaternion` columns. The driver normalizes each quaternion
# and sends the rotation vector nearest the previous one; measured poses are logged back as
# quaternions (of the sign nearest the commanded one).
# Limits: x, y, z have their own; quaternion components have none here on purpose: a limit on
# a component is not an angular limit (|dq/dt| = |omega| / 2 over the whole quaternion), so the
# tool's angular velocity and acceleration are limited on the rotation group in the path file.
# Host as in sim-ur5e.yaml: `motionpath sim ur -- --host 127.0.0.5`, or --port HOST.
#     motionpath stream configs/ur-tool-quaternion.yaml --device configs/devices/sim-ur5e-tool-quat.yaml
name: sim-ur5e-tool-quat
driver: ur://127.0.0.5
settings:
  controller: e-series
  lookahead_time: 0.1
  gain: 300
  speed: 0.25               # servoL speed / acceleration arguments (m/s, m/s^2)
  acceleration: 1.2
  stop_deceleration: 4.0    # rad/s^2 (per joint) for servoStop on Ctrl-C
  watchdog_hz: 10           # the controller stops the program after 100 ms without inputs
rate: 500
following_error: 0.05       # m, and quaternion components (~0.1 rad): the TCP trails ~0.1 s
approach: {speed_fraction: 0.5, tolerance: 0.001, timeout_s: 20}   # moveL to the first pose
axes:
  x:       {axis: x, unit: m, limits: {position: [-0.85, 0.85], velocity: 1.0, acceleration: 4.0}}
  y:       {axis: y, unit: m, limits: {position: [-0.85, 0.85], velocity: 1.0, acceleration: 4.0}}
  z:       {axis: z, unit: m, limits: {position: [-0.2, 1.0], velocity: 1.0, acceleration: 4.0}}
  tool.qx: {axis: qx}
  tool.qy: {axis: qy}
  tool.qz: {axis: qz}
  tool.qw: {axis: qw}
