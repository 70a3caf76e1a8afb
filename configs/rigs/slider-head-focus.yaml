# A camera slider on a GRBL board, a Dynamixel pan/tilt head and a focus servo on a Maestro,
# playing one move together (one clock, one pre-flight, one stop), all on simulators:
#     motionpath stream configs/slider-head-focus.yaml --rig configs/rigs/slider-head-focus.yaml
# Each device keeps its own rate (GRBL 25 Hz, Dynamixel 200 Hz, Maestro 50 Hz) on the one
# timeline. For real hardware give each device its port (e.g. /dev/ttyUSB0).
name: slider-head-focus
devices:
  slider:
    file: ../devices/sim-grbl-slider.yaml
    only: [slide]                   # of that file's axes, only the slide: the head is a device
  head:
    file: ../devices/sim-pan-tilt.yaml
    max_comm_errors: 5              # the file's 3, with room for a host busy running three
                                    # simulators beside the rig (a lost reply is retried)
  focus:                            # an inline device section: a device file's keys
    driver: maestro
    port: sim:maestro
    settings: {baud: 115200, pulse_range_us: [992, 2000], start: {focus: 0}}
    rate: 50
    feedback_every: 5
    following_error: 5.0            # deg of the lens ring
    on_fault: hold
    approach: {speed_fraction: 0.5, tolerance: 0.5, timeout_s: 3}
    axes:
      focus:
        axis: 0                     # Maestro channel
        unit: deg
        scale: 5.555556             # us per degree
        zero: 1500
        limits: {position: [-80, 80], velocity: 120, acceleration: 600}
