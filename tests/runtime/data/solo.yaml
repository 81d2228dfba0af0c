# One robot (tests/runtime/test_reference.py): nothing stops it, so its reference must be the
# planned drivable motion. solo_solution.json: 1.0 m/s on [0, 2.5), 0.4 m/s on [2.5, L).
points:
  xy: [[0, 0], [0.9, 0]]
  production: 0.1
avoidance: {safety_distance: 0.1, braking_deceleration: 1.0, reaction_latency: 0.05}
robots:
  - name: a
    path: {circle: {center: [0.0, 0.0], radius: 0.8}, tolerance: 0.002}
    footprint: {radius: 0.7}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    body_radius: 0.1
    start: 1.0
