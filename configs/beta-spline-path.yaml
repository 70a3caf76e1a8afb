# A slider-and-lift move as a beta-spline (docs/splines.md, "Beta-splines"). Like a B-spline the
# keyframes are control points (the curve does not pass through them). beta2 (tension) pulls the
# curve towards the control polygon; beta1 (bias) skews it at a key. The joints are G2 (the
# geometric curve has continuous tangent and curvature) but the motion in time is only C1 where
# beta2 > 0 (the acceleration jumps) and C0 where beta1 != 1 (the velocity jumps): `check`
# reports both, per channel and for the group. A velocity jump is an acceleration of
# |jump| * rate to a device, so this example limits only position and velocity; on a rig with
# acceleration limits keep beta1 = 1 and, with jerk limits, beta2 = 0 (then it is a B-spline).
name: Beta-spline slider and lift
rate: 200
interpolation: {type: beta-spline, beta1: 1.0, beta2: 2.0}
channels:
  slide: {unit: mm, limits: {position: [0, 1200], velocity: 450}}
  lift: {unit: mm, limits: {position: [0, 500], velocity: 450}}
groups:
  position: [slide, lift]
keyframes:
  - {t: 0, label: start, slide: 0, lift: 0}
  - {t: 1, slide: 0, lift: 0}
  - {t: 2, slide: 300, lift: 100}
  - {t: 3, label: corner, slide: 600, lift: 400, beta2: 8}
  - {t: 4, slide: 800, lift: 420, beta1: 1.2}
  - {t: 5, slide: 1000, lift: 400}
  - {t: 6, label: end, slide: 1000, lift: 400}
