# A jib swings its camera a quarter turn in front of a subject at (0, 4000, 1000) mm with the boom at
# a constant angle, keyed in world space as an exact arc (`orbit:`), while the head on the
# level platform keeps the subject framed (docs/kinematics.md, "The rig: section"). The rig's
# inverse kinematics produces swing, lift, pan and tilt; timed by arc length, the camera eases
# in and out at rest. Stream it to four simulated servos: configs/devices/sim-jib.yaml.
name: jib-move
rate: 100
space: world
timing: {mode: arclength, speed: 200, ease: {in: 2, out: 2}}   # mm/s, from rest to rest
channels:
  x: {unit: mm}
  y: {unit: mm}
  z: {unit: mm}
  swing: {unit: deg, limits: {position: [-120, 120], velocity: 30, acceleration: 30}}
  lift:  {unit: deg, limits: {position: [-30, 60], velocity: 10}}
  pan:   {unit: deg, limits: {position: [-90, 90], velocity: 30, acceleration: 30}}
  tilt:  {unit: deg, limits: {position: [-45, 45], velocity: 10}}
groups:
  position: [x, y, z]
orbit:                      # the camera's path: an arc about the jib's column
  group: position
  centre: [0, 0, 1950]      # pivot height + arm_length sin(lift) + tilt_height
  radius: 1732.0508076      # arm_length cos(30 deg)
  normal: [0, 0, 1]
  start_deg: 45              # from +x: the arm swings from -45 to 45 deg
  sweep_deg: 90
  t: [0, 10]                # keyframe time (the arc-length law retimes it)
rig:
  model: jib
  mount: {position: [0, 0, 0]}
  pivot: [0, 0, 800]        # the boom's pivot on the column
  arm_length: 2000
  level: true               # a parallelogram keeps the platform level
  head: {tilt_height: 150}
  camera: [x, y, z]
  point: [0, 4000, 1000]
  joints: {swing: swing, lift: lift, pan: pan, tilt: tilt}
