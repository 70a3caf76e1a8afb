# A belt-driven slider and a pan/tilt head, three Dynamixel XM430 servos on one simulated bus.
# The slide is a linear axis: a GT2 belt on a 75-tooth pulley moves the carriage 150 mm per servo
# turn, so the axis converts with `scale: 27.306667` ticks per mm (4096 / 150; `ticks_per_rev`
# takes angular units only) in extended position mode (+-256 turns, +-38 m of belt). For the
# world-space path configs/slider-head-orbit.yaml (its `rig:` produces slide, pan and tilt):
#   motionpath stream configs/slider-head-orbit.yaml --device configs/devices/sim-slider-head.yaml
name: sim-slider-head
driver: dynamixel
port: sim:dynamixel
settings:
  baud: 1000000
  model: 1020                       # XM430-W350
  operating_mode: extended_position
  return_delay_us: 0
  profile_velocity: 0
  profile_acceleration: 0
  watchdog_ms: 300                  # servos stop by themselves if the stream dies (300 ms: a shared host stalls)
  fast_sync_read: auto
rate: 100                           # Hz
feedback_every: 2
max_comm_errors: 3
on_fault: torque_off
on_end: hold
approach: {speed_fraction: 0.5, tolerance: 0.5, timeout_s: 20}
axes:
  slide:
    axis: 1
    unit: mm
    scale: 27.306667                # ticks per mm: 4096 ticks per 150 mm of belt
    zero: 15701                     # ticks at slide 0: the carriage powers up at -500 mm
    following_error: 10             # mm
    limits: {position: [-550, 550], velocity: 100, acceleration: 200}
  pan:
    axis: 2
    unit: deg
    ticks_per_rev: 4096
    zero: 2048
    following_error: 5              # deg
    limits: {position: [-170, 170], velocity: 200, acceleration: 800}
  tilt:
    axis: 3
    unit: deg
    ticks_per_rev: 4096
    zero: 2048
    direction: -1
    following_error: 5
    limits: {position: [-45, 45], velocity: 120, acceleration: 600}
