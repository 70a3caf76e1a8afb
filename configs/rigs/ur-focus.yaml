# A UR arm (servoJ at its controller's 500 Hz) with a focus servo on a Maestro (50 Hz), playing
# one move on one clock; both on simulators:
#     motionpath stream configs/ur-focus.yaml --rig configs/rigs/ur-focus.yaml
# The arm moves itself to the first sample (moveJ) while the focus approaches alongside; the
# path starts once both are there. For a real arm give its address as the port (192.168.0.10).
name: ur-focus
devices:
  arm:
    file: ../devices/sim-ur5e.yaml
    port: sim:ur                    # start a simulated controller for the run
    feedback_every: 5               # read the joints every 5th cycle: the rig's cycle has room
                                    # for the lens too (the file reads every 2 ms)
  lens:
    driver: maestro
    port: sim:maestro
    settings: {baud: 115200, pulse_range_us: [992, 2000], start: {focus: 0}}
    rate: 50
    feedback_every: 5
    following_error: 5.0
    approach: {speed_fraction: 0.5, tolerance: 0.5, timeout_s: 5}
    axes:
      focus:
        axis: 0
        unit: deg
        scale: 5.555556
        zero: 1500
        limits: {position: [-80, 80], velocity: 120, acceleration: 600}
