# A slider move with a pan/tilt head and a focus pull, for a rig of three controllers
# (configs/rigs/slider-head-focus.yaml: GRBL slider, Dynamixel head, Maestro focus servo).
name: Slider, head and focus pull
rate: 100
interpolation: {type: natural, ends: clamped}   # start and stop at rest
channels:
  slide: {unit: mm, limits: {position: [0, 1200], velocity: 250, acceleration: 400}}
  pan:   {unit: deg, limits: {position: [-170, 170], velocity: 40, acceleration: 60}}
  tilt:  {unit: deg, limits: {position: [-45, 45], velocity: 20, acceleration: 40}}
  focus: {unit: deg, limits: {position: [-80, 80], velocity: 60, acceleration: 120}}  # lens ring
keyframes:
  - {t: 0,   label: start, slide: 0,   pan: -10, tilt: 0, focus: -20}
  - {t: 1.5, label: mid,   slide: 150, pan: 5,   tilt: 4, focus: 10}
  - {t: 3,   label: end,   slide: 300, pan: 15,  tilt: 2, focus: 30}
