# Points and production from a CSV file (columns x,y,production; paths are relative to this
# file's folder), a path from a GeoJSON LineString, and consumption given per point.
points:
  csv: field_points.csv
robots:
  - name: surveyor
    path: {file: loop.geojson}
    footprint: {radius: 1.2}
    consumption: [1.0, 1.0, 1.5, 1.5, 1.0, 0.8, 0.8]   # one value per point
    speed:
      min: 0.1
      max: 1.0
      overrides:
        - {from: 6.0, to: 7.2, max: 0.3}   # the short east side
    basis: {kind: aligned}
