# Stop motion across two controllers: a DFMoco pan/tilt head and a GRBL slider. Frame by frame,
# both move to each frame at once, the rig waits until both are still, then fires the camera
# hook once (both on simulators):
#     motionpath stream configs/stop-motion-head.yaml --rig configs/rigs/stop-motion.yaml \
#         --frames --frame-hook "echo frame {frame}"
name: stop-motion
devices:
  head:
    file: ../devices/sim-dfmoco-head.yaml
    only: [pan, tilt]               # the slide is on the GRBL board
    settings: {pulse_rate: {pan: 2000, tilt: 800}}   # the file's other settings stay
  slider:
    file: ../devices/sim-grbl-slider.yaml
    only: [slide]
