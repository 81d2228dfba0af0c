# The minimal scenario form: explicit points and one closed polyline per robot.
# Load it with `persimon coverage examples/minimal.yaml -o coverage.json`.
points:
  xy: [[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [2, 1.5], [2, -1.5]]   # metres
  production: 0.1                # field units per second, the same at every point
robots:
  - name: r1
    path: {waypoints: [[-1, -0.5], [5, -0.5], [5, 0.5], [-1, 0.5]]}   # closed: the last joins the first
    footprint: {radius: 0.8}     # closed disk, metres
    consumption: 2.0             # field units per second while covered
    speed: {min: 0.1, max: 1.0}  # m/s
    basis: {kind: rectangular, count: 40}
    start: 0.0                   # arc length of the start position, metres
  - name: r2
    path: {waypoints: [[2, -2.2], [3.2, 0], [2, 2.2], [0.8, 0]]}
    footprint: {radius: 0.8}
    consumption: 1.5
    speed: {min: 0.2, max: 0.8}
    basis: {kind: rectangular, count: 20}
