# A jib of four Dynamixel XM430 servos on one simulated bus: swing and lift drive the boom
# (through a 10:1 reduction each), pan and tilt the head on its level platform. For a
# world-space path whose `rig:` produces swing, lift, pan and tilt (configs/jib-move.yaml):
#   motionpath stream configs/jib-move.yaml --device configs/devices/sim-jib.yaml --log jib-run.csv
#   motionpath export configs/jib-move.yaml --world --log jib-run.csv -o camera.csv
name: sim-jib
driver: dynamixel
port: sim:dynamixel
settings:
  baud: 1000000
  model: 1020                       # XM430-W350
  operating_mode: extended_position
  return_delay_us: 0
  profile_velocity: 0               # the streamer shapes the motion
  profile_acceleration: 0
  watchdog_ms: 300                  # servos stop by themselves if the stream dies (300 ms: a shared host stalls)
  fast_sync_read: auto
rate: 100                           # Hz
feedback_every: 2
following_error: 5.0                # deg
max_comm_errors: 3
on_fault: torque_off
on_end: hold
approach: {speed_fraction: 0.5, tolerance: 0.5, timeout_s: 20}
axes:
  swing:
    axis: 1
    unit: deg
    ticks_per_rev: 4096
    gear_ratio: 10                  # 10 servo turns per turn of the column
    zero: 2048                      # ticks at 0 deg (where the servos power up)
    limits: {position: [-120, 120], velocity: 25, acceleration: 50}
  lift:
    axis: 2
    unit: deg
    ticks_per_rev: 4096
    gear_ratio: 10
    zero: 2048                      # ticks at 0 deg (where the servos power up)
    limits: {position: [-30, 60], velocity: 25, acceleration: 50}
  pan:
    axis: 3
    unit: deg
    ticks_per_rev: 4096
    zero: 2048
    limits: {position: [-170, 170], velocity: 200, acceleration: 800}
  tilt:
    axis: 4
    unit: deg
    ticks_per_rev: 4096
    zero: 2048
    direction: -1
    limits: {position: [-45, 45], velocity: 120, acceleration: 600}
