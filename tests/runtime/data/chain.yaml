# Three robots on a chain of crossing circles (tests/runtime): a crosses b, b crosses c.
# Runtime zones (tracking margin 0.05 m), path length 9.41 m each:
#   zone 0: a [8.28, 10.55] (wraps past 0), b [3.57, 5.84];  zone 1: b [8.28, 10.55], c [3.57, 5.84]
# Starts are outside every zone.
points:
  xy: [[0, 0], [2.8, 0], [5.6, 0], [1.4, 0], [4.2, 0], [-1.5, 0], [7.1, 0], [2.8, 1.5], [2.8, -1.5]]
  production: 0.1
avoidance: {safety_distance: 0.1, braking_deceleration: 2.0, reaction_latency: 0.05}
robots:
  - name: a
    path: {circle: {center: [0.0, 0.0], radius: 1.5}, tolerance: 0.005}
    footprint: {radius: 1.0}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    body_radius: 0.15
    start: 3.0
  - name: b
    path: {circle: {center: [2.8, 0.0], radius: 1.5}, tolerance: 0.005}
    footprint: {radius: 1.0}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    body_radius: 0.15
    start: 2.0
  - name: c
    path: {circle: {center: [5.6, 0.0], radius: 1.5}, tolerance: 0.005}
    footprint: {radius: 1.0}
    consumption: 2.0
    speed: {min: 0.2, max: 1.0}
    body_radius: 0.15
    start: 6.5
