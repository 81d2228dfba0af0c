# A mixed team (tests/runtime/test_quadrotor.py): a ground unicycle a, and two quadrotors b, c
# flying at 1.5 m (downwash 0.5 m) above it: b and c conflict where their circles cross; a,
# under both (1.5 >= 0.5 + 0.1), conflicts with neither.
points:
  xy: [[0, 0], [1.2, 0], [0.6, 0.9], [0.6, -0.9], [-0.9, 0], [2.1, 0]]
  production: 0.1
avoidance: {safety_distance: 0.1, braking_deceleration: 1.0, reaction_latency: 0.05}
robots:
  - name: a
    path: {circle: {center: [0.6, 0.0], radius: 0.8}, tolerance: 0.002}
    footprint: {radius: 0.7}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    body_radius: 0.1
    start: 0.0
  - name: b
    path: {circle: {center: [0.0, 0.0], radius: 0.8}, tolerance: 0.002}
    footprint: {radius: 0.7}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    body_radius: 0.1
    start: 2.5
    model: {kind: quadrotor, altitude: 1.5, max_tilt_deg: 15, max_thrust_ratio: 2.0, downwash: 0.5}
  - name: c
    path: {circle: {center: [1.2, 0.0], radius: 0.8}, tolerance: 0.002}
    footprint: {radius: 0.7}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    body_radius: 0.1
    start: 0.3
    model: {kind: quadrotor, altitude: 1.5, max_tilt_deg: 15, max_thrust_ratio: 2.0, downwash: 0.5}
