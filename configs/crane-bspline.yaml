# A camera crane move as a cubic B-spline (docs/splines.md, "B-splines"). The keyframes are the
# B-spline's CONTROL POINTS, not points the camera passes through: the curve is pulled towards
# them and stays, segment by segment, inside the convex hull of four consecutive ones, so the
# clearance of the control polygon is the clearance of the move. It starts on the first control
# point and ends on the last (clamped knots t0 x4, (t1+t2+t3)/3 ..., t_n x4). The first and last
# control points are given three times: the crane then leaves and arrives at rest with zero
# acceleration, so even its start and stop have no jerk spike. C2 everywhere.
name: Crane B-spline rise
rate: 100
interpolation: {type: bspline}
channels:
  x: {unit: m, limits: {velocity: 1.5, acceleration: 2.0, jerk: 4.0}}
  y: {unit: m, limits: {velocity: 1.5, acceleration: 2.0, jerk: 4.0}}
  z: {unit: m, limits: {position: [0.3, 4.0], velocity: 1.0, acceleration: 1.5, jerk: 3.0}}
  focus: {unit: m, interpolation: {type: natural}, limits: {position: [0.5, 20]}}
groups:
  position: [x, y, z]
keyframes:
  - {t: 0, label: low, x: 0.0, y: 0.0, z: 0.5, focus: 2.0}
  - {t: 1, x: 0.0, y: 0.0, z: 0.5}
  - {t: 2, x: 0.0, y: 0.0, z: 0.5}
  - {t: 3, label: clear the rail, x: 0.3, y: 0.1, z: 1.6, focus: 3.0}
  - {t: 5, x: 1.4, y: 0.6, z: 2.6}
  - {t: 7, label: over, x: 2.0, y: 1.5, z: 3.2, focus: 6.0}
  - {t: 8, x: 2.2, y: 2.0, z: 3.4}
  - {t: 9, x: 2.2, y: 2.0, z: 3.4}
  - {t: 10, label: hold, x: 2.2, y: 2.0, z: 3.4, focus: 6.5}
