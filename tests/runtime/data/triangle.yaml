# Three robots on mutually crossing circles (tests/runtime): one three-way collision zone.
# Starts are outside the runtime zone. triangle_solution.json: persimon solve (margin LP).
points:
  xy: [[0, 0], [2, 0], [1, 1.7], [1, 0.5], [-1.2, 0], [3.2, 0], [1, 2.9], [0.5, 1], [1.5, 1], [1, -0.8]]
  production: 0.1
avoidance: {safety_distance: 0.1, braking_deceleration: 2.0, reaction_latency: 0.05}
robots:
  - name: a
    path: {circle: {center: [0.0, 0.0], radius: 1.2}, tolerance: 0.005}
    footprint: {radius: 1.0}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    basis: {kind: rectangular, count: 16}
    body_radius: 0.15
    start: 3.0
  - name: b
    path: {circle: {center: [2.0, 0.0], radius: 1.2}, tolerance: 0.005}
    footprint: {radius: 1.0}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    basis: {kind: rectangular, count: 16}
    body_radius: 0.15
    start: 5.5
  - name: c
    path: {circle: {center: [1.0, 1.7], radius: 1.2}, tolerance: 0.005}
    footprint: {radius: 1.0}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    basis: {kind: rectangular, count: 16}
    body_radius: 0.15
    start: 1.0
