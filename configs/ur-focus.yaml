# An arm move with a focus pull on a separate lens controller (configs/rigs/ur-focus.yaml: a UR
# arm at 500 Hz and a focus servo on a Maestro at 50 Hz, on one timeline).
name: Arm sweep with a focus pull
rate: 125
interpolation: {type: natural, ends: clamped}
channels:
  j1: {unit: deg, limits: {position: [-360, 360], velocity: 60, acceleration: 120}}
  j2: {unit: deg, limits: {position: [-360, 360], velocity: 60, acceleration: 120}}
  j3: {unit: deg, limits: {position: [-180, 180], velocity: 60, acceleration: 120}}
  j4: {unit: deg, limits: {position: [-360, 360], velocity: 90, acceleration: 180}}
  j5: {unit: deg, limits: {position: [-360, 360], velocity: 90, acceleration: 180}}
  j6: {unit: deg, limits: {position: [-360, 360], velocity: 90, acceleration: 180}}
  focus: {unit: deg, limits: {position: [-80, 80], velocity: 60, acceleration: 120}}
keyframes:
  - {t: 0, label: home,  j1: 0,  j2: -90, j3: 90,  j4: -90,  j5: -90, j6: 0,  focus: -10}
  - {t: 1.5, label: out, j1: 20, j2: -80, j3: 95,  j4: -100, j5: -90, j6: 10, focus: 15}
  - {t: 3, label: back,  j1: 5,  j2: -88, j3: 92,  j4: -92,  j5: -90, j6: 2,  focus: 25}
