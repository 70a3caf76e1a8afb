# A slider with a pan/tilt head, keyed in world space: the carriage runs 1 m along the rail
# while the head keeps a subject at (0, 1500, 1000) mm centred (docs/kinematics.md, "The rig:
# section"). Only the camera's position is keyed; the joints (slide, pan, tilt) are produced by
# the rig's inverse kinematics and checked against their limits like any channel.
# Stream it to two simulated servos and a belt-driven slide: configs/devices/sim-slider-head.yaml.
name: slider-head-orbit
rate: 100
space: world
interpolation: {type: natural, ends: rest}   # start and stop at rest, no acceleration step
channels:
  x: {unit: mm}
  y: {unit: mm}
  z: {unit: mm}
  slide: {unit: mm, limits: {position: [-550, 550], velocity: 100, acceleration: 60}}
  pan:   {unit: deg, limits: {position: [-90, 90], velocity: 20, acceleration: 20}}
  tilt:  {unit: deg, limits: {position: [-30, 30], velocity: 10, acceleration: 20}}
rig:
  model: slider-head
  mount: {position: [0, 0, 800]}        # the rail 800 mm up, along the world's x
  axes: [[1, 0, 0]]
  head: {tilt_height: 120, nodal_offset: [0, 0, 0]}   # the lens's nodal point on the tilt axis
  camera: [x, y, z]
  point: [0, 1500, 1000]
  joints: {slide: slide, pan: pan, tilt: tilt}
keyframes:
  - {t: 0,  label: left,   x: -500, y: 0, z: 920}
  - {t: 10, label: middle, x: 0,    y: 0, z: 920}
  - {t: 20, label: right,  x: 500,  y: 0, z: 920}
