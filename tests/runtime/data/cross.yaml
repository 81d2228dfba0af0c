# Two robots on crossing circles (tests/runtime/test_agreement.py): one collision zone, and
# two-cell profiles (cross_solution.json: 1.0 m/s on the first half of each loop, 0.5 m/s on
# the second) so the drivable motion brakes before the slow half and accelerates after it.
points:
  xy: [[0, 0], [1.2, 0], [-0.9, 0], [2.1, 0], [0.6, 0.9], [0.6, -0.9], [0.6, 0]]
  production: 0.1
avoidance: {safety_distance: 0.1, braking_deceleration: 1.0, reaction_latency: 0.05}
robots:
  - name: a
    path: {circle: {center: [0.0, 0.0], radius: 0.8}, tolerance: 0.002}
    footprint: {radius: 0.7}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    body_radius: 0.1
    start: 2.5
  - name: b
    path: {circle: {center: [1.2, 0.0], radius: 0.8}, tolerance: 0.002}
    footprint: {radius: 0.7}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    body_radius: 0.1
    start: 0.3
