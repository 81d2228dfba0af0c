# persimon demo scenario, in the spirit of Figure 1 of the seed talk: three robots with
# heterogeneous footprints on different closed paths over a production map with hot spots.
#
# The region is a 10 m x 8 m rectangle with chamfered corners, sampled every 0.2 m
# (about 1 900 points). The outer robot's footprint sweeps a 2.8 m band along the border;
# the circle and the ellipse sweep the two halves of the interior, so every point is covered
# by at least one robot (checked by the demo test through the solver). Each robot accelerates
# and brakes at most 0.5 m/s² (a small indoor robot): solve plans drivable ramps, and
# stop-and-go brakes to rest and restarts within those limits.
points:
  grid:
    polygon: [[1.0, 0.0], [9.0, 0.0], [10.0, 1.0], [10.0, 7.0],
              [9.0, 8.0], [1.0, 8.0], [0.0, 7.0], [0.0, 1.0]]
    spacing: 0.2
  production:
    base: 0.03
    bumps:
      - {center: [2.0, 6.5], sigma: 0.9, amplitude: 0.45}
      - {center: [8.2, 1.6], sigma: 1.1, amplitude: 0.35}
      - {center: [3.4, 4.0], sigma: 0.7, amplitude: 0.30}
      - {center: [7.0, 4.6], sigma: 0.6, amplitude: 0.25}

robots:
  - name: perimeter
    path:
      rounded_rectangle: {center: [5.0, 4.0], width: 8.0, height: 6.0, corner_radius: 1.2}
      tolerance: 0.005
    footprint: {radius: 1.4}
    consumption: 3.0
    speed: {min: 0.1, max: 1.0, max_accel: 0.5, max_decel: 0.5}
    basis: {kind: rectangular, count: 48}
  - name: circle
    path:
      circle: {center: [3.4, 4.0], radius: 1.2}
      tolerance: 0.005
    footprint: {radius: 1.3}
    consumption: 2.0
    speed: {min: 0.1, max: 0.6, max_accel: 0.5, max_decel: 0.5}
    basis: {kind: rectangular, count: 32}
  - name: ellipse
    path:
      ellipse: {center: [6.4, 4.0], a: 1.6, b: 1.0, angle: 0.3}
      tolerance: 0.005
    footprint: {radius: 1.1}
    consumption: 2.0
    speed: {min: 0.1, max: 0.6, max_accel: 0.5, max_decel: 0.5}
    basis: {kind: rectangular, count: 32}
