# A closed loop: the camera orbits a turntable while the table turns one full revolution.
# With `closed: true` the last keyframe closes the loop: x and y return to their start, the table
# angle advances by 360 deg per loop, and velocity and acceleration are periodic (C2 at the seam).
# A stream plays the loop once, from rest to rest: the orbit runs at constant speed along the
# camera's circle and eases in and out over 3 s (keyframe timing would start at 750 mm/s).
name: Turntable orbit
rate: 50
closed: true
interpolation: {type: natural}
timing: {mode: arclength, duration: 16, ease: {in: 3, out: 3}, group: position}
channels:
  x: {unit: mm, limits: {position: [-1600, 1600], velocity: 800, acceleration: 800}}
  y: {unit: mm, limits: {position: [-1600, 1600], velocity: 800, acceleration: 800}}
  table: {unit: deg, limits: {velocity: 40, acceleration: 40}}
  tilt: {unit: deg, interpolation: {type: catmull-rom}, limits: {position: [-30, 30], velocity: 10, acceleration: 20}}
groups:
  position: [x, y]
keyframes:
  - {t: 0,  x: 1500,  y: 0,     table: 0,   tilt: -10}
  - {t: 3,  x: 0,     y: 1500,  table: 90,  tilt: -5}
  - {t: 6,  x: -1500, y: 0,     table: 180, tilt: -12}
  - {t: 9,  x: 0,     y: -1500, table: 270, tilt: -5}
  - {t: 12, x: 1500,  y: 0,     table: 360, tilt: -10}
