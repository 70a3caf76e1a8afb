# A UR5e tool (TCP) path whose orientation is a rotation group keyed and streamed as unit
# quaternions [qx, qy, qz, qw] (scalar last). Stream it with
# configs/devices/sim-ur5e-tool-quat.yaml: the device axes take the group's output columns
# tool.qx .. tool.qw next to x, y, z, and the ur driver turns each sample into the servoL
# rotation vector (nearest the previous one). It starts at the simulator's home pose (TCP
# pointing down: a half turn about (1, 1, 0)), traces the rectangle of configs/ur-tool-path.yaml
# while turning the tool 0.2 rad about its own axis and tilting it 0.15 rad about its x axis,
# and comes back. The angular limits below are checked on the rotation, before anything moves.
name: UR5e tool rectangle, quaternion orientation
rate: 500
interpolation: {type: catmull-rom, ends: clamped}
channels:
  x: {unit: m, limits: {position: [-0.8, 0.8], velocity: 0.25, acceleration: 1.0}}
  y: {unit: m, limits: {position: [-0.8, 0.8], velocity: 0.25, acceleration: 1.0}}
  z: {unit: m, limits: {position: [0.05, 0.9], velocity: 0.25, acceleration: 1.0}}
rotations:
  tool:
    form: quaternion          # keys [x, y, z, w], normalized at load
    degrees: false            # angular limits in rad/s, rad/s^2
    interpolation: {type: squad, ends: clamped}
    output: quaternion        # columns tool.qx, tool.qy, tool.qz, tool.qw
    limits: {angular_velocity: 0.5, angular_acceleration: 2.0}
keyframes:
  - {t: 0.0, label: home, x: -0.4919, y: -0.1333, z: 0.4879, tool: [0.707107, 0.707107, 0, 0]}
  - {t: 1.0, x: -0.4419, y: -0.1333, z: 0.4879, tool: [0.774167, 0.632981, 0, 0]}
  - {t: 2.0, x: -0.4419, y: -0.1333, z: 0.4379, tool: [0.771991, 0.631202, -0.047429, -0.058008]}
  - {t: 3.0, x: -0.4919, y: -0.1333, z: 0.4379, tool: [0.705119, 0.705119, -0.052983, -0.052983]}
  - {t: 4.0, label: home, x: -0.4919, y: -0.1333, z: 0.4879, tool: [0.707107, 0.707107, 0, 0]}
