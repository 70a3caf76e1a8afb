# A dolly move keyed the way an animator keys it in Blender's graph editor: Bezier keys with
# handles (docs/path-format.md, "Bezier keys with handles"). Handle offsets are [dt, dv] from the
# key, dt in the keyframe's time unit (frames here, at `fps`), dv in the channel's unit.
name: Bezier dolly with pan
fps: 24
rate: 100
channels:
  dolly:
    unit: mm
    limits: {position: [0, 2000], velocity: 600, acceleration: 1200}
    interpolation: {type: bezier}              # keys default to auto-clamped handles
  pan:
    unit: deg
    limits: {velocity: 60}
    interpolation: {type: bezier, handles: auto}
keyframes:
  - {frame: 0, dolly: 0, pan: -20, label: start}
  - frame: 48
    dolly: 600
    pan: -5
    handles:
      dolly: {type: aligned, left: [-12, -150], right: [16, 200]}
  - frame: 96
    dolly: 1500
    pan: 10
    handles:
      dolly: {left: [-20, -200], right: [10, 100]}    # free (here collinear: C1)
      pan: vector
  - {frame: 144, dolly: 1600, pan: 15, label: end}
