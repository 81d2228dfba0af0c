# Persistent monitoring of a variance field (theory §8): a robot on a circle with a poor sensor
# and one region where the monitored quantity changes fast (high process noise).
#   persimon solve examples/kalman_hotspot.yaml -o sol.json
#   persimon simulate examples/kalman_hotspot.yaml --solution sol.json --duration 600 -o sim.json
points:
  grid: {spacing: 0.5, rectangle: [-2.5, -2.5, 2.5, 2.5]}
  production: 0.0            # unused by the variance field
robots:
  - name: r1
    path: {circle: {center: [0, 0], radius: 2.0}}
    footprint: {radius: 2.1}
    consumption: 1.0
    speed: {min: 0.1, max: 1.0}
    basis: {kind: rectangular, count: 30}
field:
  model: kalman
  process_noise: {base: 0.01, bumps: [{center: [2.0, 0.0], sigma: 0.5, amplitude: 2.0}]}
  measurement_noise: 20.0
