# A template for your own rig, and the device the README's 30-second move streams to: the
# in-memory loopback device (no hardware) with the move's two axes. For a real rig, copy this
# file, set `driver:` and `port:` (see docs/devices.md), and the axes' conversions.
name: my-rig
driver: loopback
rate: 100
axes:
  slide: {axis: 0, unit: mm, limits: {position: [0, 1200], velocity: 300, acceleration: 500}}
  pan:   {axis: 1, unit: deg, limits: {velocity: 60, acceleration: 120}}
