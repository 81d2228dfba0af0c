"""Small scenarios shared by the CLI tests."""

from __future__ import annotations

#: One robot on a 6 m x 1 m loop over seven points, ten cells: solves in milliseconds.
ONE_ROBOT_10_CELLS = """
points:
  xy: [[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [2, 0.9], [2, -0.9]]
  production: 0.1
robots:
  - name: r1
    path: {waypoints: [[-1, -0.5], [5, -0.5], [5, 0.5], [-1, 0.5]]}
    footprint: {radius: 0.8}
    consumption: 2.0
    speed: {min: 0.1, max: 1.0}
    basis: {kind: rectangular, count: 10}
"""
