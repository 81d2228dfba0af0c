# Two circles of radius 2 whose centres are 2.5 m apart (two crossings): the first layout of
# scripts/policy_study.py and tests/avoidance/layouts.py.
points:
  xy: [[-2.0, 0.0], [4.5, 0.0]]
  production: 0.05
robots:
  - name: a
    path: {circle: {center: [0.0, 0.0], radius: 2.0}, tolerance: 0.01}
    footprint: {radius: 0.6}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    basis: {kind: rectangular, count: 12}
    start: 0.0
    body_radius: 0.2
  - name: b
    path: {circle: {center: [2.5, 0.0], radius: 2.0}, tolerance: 0.01}
    footprint: {radius: 0.6}
    consumption: 2.0
    speed: {min: 0.2, max: 0.8}
    basis: {kind: rectangular, count: 12}
    start: 1.0
    body_radius: 0.2
