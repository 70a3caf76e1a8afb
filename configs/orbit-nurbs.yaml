# An exact orbit: the camera circles a subject at (0, 0, 1.5) m at a radius of exactly 4 m, as a
# rational curve (a degree-2 NURBS made by `orbit:`, Piegl and Tiller's circle: four quarter arcs,
# middle weights cos 45 deg), and keeps the subject framed with `look_at`. Keyed with 8 points, a
# closed Catmull-Rom orbit (configs/orbit-look-at.yaml keys 4) misses the radius by up to 34 mm
# between keys, a natural spline by 4.6 mm (docs/splines.md, "Rational splines"). Timed by arc
# length, the camera eases in, runs at a constant 1.5 m/s, where its acceleration is
# v^2 / R = 0.5625 m/s^2 towards the subject, and eases out to rest where it began (in keyframe
# time a rational arc's speed would vary by 17 %, and its acceleration jump at the arcs' joints).
name: orbit-nurbs
rate: 60
timing: {mode: arclength, speed: 1.5, ease: {in: 3, out: 3}}   # from rest to rest
channels:
  x: {unit: m, limits: {velocity: 2, acceleration: 1.5}}
  y: {unit: m, limits: {velocity: 2, acceleration: 1.5}}
  z: {unit: m, limits: {position: [0.5, 3]}}
  pan: {unit: deg, limits: {velocity: 30, acceleration: 30}}
  tilt: {unit: deg, limits: {position: [-45, 45], velocity: 20}}
  focus: {unit: m, limits: {position: [0.5, 20]}}
  roll: {unit: deg}        # level, and a lens at 35 mm: for a FreeD receiver, which takes all
  zoom: {unit: mm}
groups:
  position: [x, y, z]
orbit:
  group: position
  centre: [0, 0, 2]        # the circle's centre: 0.5 m above the subject, so the camera looks down
  radius: 4
  normal: [0, 0, 1]        # a horizontal circle, counter-clockwise seen from above
  start_deg: 0             # from +x
  sweep_deg: 360
look_at:
  camera: [x, y, z]
  point: [0, 0, 1.5]
  pan: pan
  tilt: tilt
keyframes:                 # the orbit makes x, y, z; these key the rest (the times are keyframe
  - {t: 0, label: front, focus: 4.03, roll: 0, zoom: 35}   # time, mapped onto the orbit's
  - {t: 6, label: back, focus: 4.03, roll: 0, zoom: 35}    # start, middle and end)
  - {t: 12, label: front, focus: 4.03, roll: 0, zoom: 35}
