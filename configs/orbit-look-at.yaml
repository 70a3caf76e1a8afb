# A camera orbits a subject at (0, 0, 1.5) m and keeps it framed (Flair-style target tracking):
# pan and tilt are produced by `look_at`, never keyed, and checked against their limits.
# See docs/path-format.md, "Rotations and look-at". A stream plays the loop once, from rest to
# rest: the camera runs at constant speed along its orbit, easing in and out over 3 s.
name: orbit-look-at
rate: 100
closed: true
interpolation: {type: catmull-rom}
timing: {mode: arclength, duration: 18, ease: {in: 3, out: 3}, group: position}
channels:
  x: {unit: m, limits: {velocity: 3, acceleration: 3}}
  y: {unit: m, limits: {velocity: 3, acceleration: 3}}
  z: {unit: m, limits: {position: [0.5, 3]}}
  pan: {unit: deg, limits: {velocity: 60, acceleration: 60, jerk: 200}}
  tilt: {unit: deg, limits: {position: [-45, 45], velocity: 20}}
groups:
  position: [x, y, z]
look_at:
  camera: [x, y, z]
  point: [0, 0, 1.5]
  pan: pan
  tilt: tilt
keyframes:
  - {t: 0, label: front, x: 4, y: 0, z: 2}
  - {t: 3, label: left, x: 0, y: 4, z: 2.5}
  - {t: 6, label: back, x: -4, y: 0, z: 2}
  - {t: 9, label: right, x: 0, y: -4, z: 1.5}
  - {t: 12, label: front, x: 4, y: 0, z: 2}
