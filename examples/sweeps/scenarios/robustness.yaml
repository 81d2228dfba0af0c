# The two-robot scenario of scripts/robustness_study.py: a 7 x 3 grid of points around two
# crossing loops, plus two points above and below; aligned bases (the exact optimum).
points:
  xy: [[0.0, -0.5], [0.6666666666666666, -0.5], [1.3333333333333333, -0.5], [2.0, -0.5],
       [2.6666666666666665, -0.5], [3.333333333333333, -0.5], [4.0, -0.5],
       [0.0, 0.0], [0.6666666666666666, 0.0], [1.3333333333333333, 0.0], [2.0, 0.0],
       [2.6666666666666665, 0.0], [3.333333333333333, 0.0], [4.0, 0.0],
       [0.0, 0.5], [0.6666666666666666, 0.5], [1.3333333333333333, 0.5], [2.0, 0.5],
       [2.6666666666666665, 0.5], [3.333333333333333, 0.5], [4.0, 0.5],
       [2.0, 1.5], [2.0, -1.5]]
  production: 0.1
robots:
  - name: r1
    path: {waypoints: [[-1, -0.5], [5, -0.5], [5, 0.5], [-1, 0.5]]}
    footprint: {radius: 0.8}
    consumption: 2.0
    speed: {min: 0.1, max: 1.0}
    basis: {kind: aligned}
  - name: r2
    path: {waypoints: [[2, -2.2], [3.2, 0], [2, 2.2], [0.8, 0]]}
    footprint: {radius: 0.8}
    consumption: 1.5
    speed: {min: 0.2, max: 0.8}
    basis: {kind: aligned}
    start: 1.0
