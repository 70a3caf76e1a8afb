# A pan/tilt head (two Dynamixel servos in the demo): look left, sweep right, come back to centre.
name: Pan/tilt sweep
rate: 100
interpolation: {type: natural, ends: rest}   # C2 inside, and it starts and stops at rest with no acceleration step
channels:
  pan:
    unit: deg
    limits: {position: [-90, 90], velocity: 60, acceleration: 120}
  tilt:
    unit: deg
    limits: {position: [-30, 30], velocity: 30, acceleration: 80}
keyframes:
  - {t: 0.0, label: centre, pan: 0,   tilt: 0}
  - {t: 1.5, label: left,   pan: -40, tilt: 10}
  - {t: 4.0, label: right,  pan: 45,  tilt: -8}
  - {t: 5.5, label: up,     pan: 20,  tilt: 15}
  - {t: 7.0, label: centre, pan: 0,   tilt: 0}
