# One robot on a square polyline (tests/runtime/test_run.py): its 90° corners are fed forward
# as zero curvature, so at 1 m/s the unicycle cuts them by ~0.2 m, beyond the 0.05 m margin.
points:
  xy: [[0, 0], [2, 2]]
  production: 0.1
avoidance: {safety_distance: 0.1, braking_deceleration: 1.0, reaction_latency: 0.05}
robots:
  - name: a
    path: {waypoints: [[0, 0], [4, 0], [4, 3], [0, 3]]}
    footprint: {radius: 0.7}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    body_radius: 0.1
    start: 1.0
