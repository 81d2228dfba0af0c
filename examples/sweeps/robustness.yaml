# scripts/robustness_study.py as a sweep: the margin-optimal controllers simulated with the
# true production p + e, e = x B for x below and above 1 (B the solved stability margin).
# Below 1 the field stays bounded; above 1 it grows by about (e - B) per second at the
# binding point, so the peak column jumps between x = 0.9 and x = 1.1.
# Run: persimon sweep examples/sweeps/robustness.yaml -o robustness.csv
#      persimon plot-sweep robustness.csv --x true_production_error_margin --y peak
scenario: scenarios/robustness.yaml
duration: 20000          # seconds, about 300 laps of the slower robot
grid:
  true_production_error_margin: [0.0, 0.5, 0.9, 1.1, 1.5]
