# Two robots on crossing circles (radius 2 m, centres 2.5 m apart: two crossings), the
# layout of tests/avoidance/layouts.py::two_loops with exact circles (the trackers feed the
# curvature forward). `persimon solve sync.yaml --objective minmax` gives a synchronised plan
# (tests/runtime/test_drift.py); one speed per robot (basis count 1), so the plan is
# drivable exactly (no speed change to ramp).
points:
  xy: [[-2.0, 0.0], [4.5, 0.0]]
  production: 0.05
robots:
  - name: a
    path: {circle: {center: [0.0, 0.0], radius: 2.0}, tolerance: 0.01}
    footprint: {radius: 0.6}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    basis: {kind: rectangular, count: 1}
    start: 0.0
    body_radius: 0.2
  - name: b
    path: {circle: {center: [2.5, 0.0], radius: 2.0}, tolerance: 0.01}
    footprint: {radius: 0.6}
    consumption: 2.0
    speed: {min: 0.2, max: 0.8}
    basis: {kind: rectangular, count: 1}
    start: 1.0
    body_radius: 0.2
