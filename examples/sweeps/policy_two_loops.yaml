# scripts/policy_study.py as a sweep, on its two-crossing layout: both supervisor policies,
# planning with the worst-case waiting (avoidance_plan) and simulating under the stop-and-go
# supervisor. The waits column is the total stop time of all robots over the run.
# Run: persimon sweep examples/sweeps/policy_two_loops.yaml -o policy.csv
scenario: scenarios/two_loops.yaml
duration: 3000
avoid_collisions: true
grid:
  policy: [fcfs, tightest-margin]
  production_scale: [0.5, 1.0]
