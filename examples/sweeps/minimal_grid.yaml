# A grid over production and footprint on examples/minimal.yaml: 3 x 2 = 6 points.
# Run: persimon sweep examples/sweeps/minimal_grid.yaml -o results.csv --jobs 2
scenario: ../minimal.yaml
duration: 300            # seconds simulated per point
grid:
  production_scale: [0.5, 1.0, 2.0]
  footprint_radius: [0.7, 0.9]
