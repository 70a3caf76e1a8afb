# The simulated UR5e (e-Series, 500 Hz) streamed as a TCP pose with servoL: axes x, y, z (m or
# mm) and rx, ry, rz (the rotation vector, rad or deg; `orientation: euler:xyz` takes Euler
# angles instead). Host as in sim-ur5e.yaml: `motionpath sim ur -- --host 127.0.0.5`, or pass the
# printed host with --port.
#     motionpath stream configs/ur-tool-path.yaml --device configs/devices/sim-ur5e-tool.yaml
name: sim-ur5e-tool
driver: ur://127.0.0.5
settings:
  controller: e-series
  lookahead_time: 0.1
  gain: 300
  speed: 0.25               # servoL speed / acceleration arguments (m/s, m/s^2)
  acceleration: 1.2
  stop_deceleration: 4.0    # rad/s^2 (per joint) for servoStop on Ctrl-C
  watchdog_hz: 10           # the controller stops the program after 100 ms without inputs
  orientation: rotvec
rate: 500
following_error: 0.05       # m or rad: the TCP trails ~0.1 s * speed
approach: {speed_fraction: 0.5, tolerance: 0.001, timeout_s: 20}   # moveL to the first pose
axes:
  x:  {axis: x, unit: m, limits: {position: [-0.85, 0.85], velocity: 1.0, acceleration: 4.0}}
  y:  {axis: y, unit: m, limits: {position: [-0.85, 0.85], velocity: 1.0, acceleration: 4.0}}
  z:  {axis: z, unit: m, limits: {position: [-0.2, 1.0], velocity: 1.0, acceleration: 4.0}}
  rx: {axis: rx, unit: rad, limits: {velocity: 1.5, acceleration: 6.0}}
  ry: {axis: ry, unit: rad, limits: {velocity: 1.5, acceleration: 6.0}}
  rz: {axis: rz, unit: rad, limits: {velocity: 1.5, acceleration: 6.0}}
