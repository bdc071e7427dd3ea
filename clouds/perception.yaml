# Perception parameters for `naograsp cloud --config clouds/perception.yaml` (these are the defaults).
# One section per stage; every key is optional; unknown keys are rejected. Units in the key names.
seed: 1                       # RANSAC's random generator
crop: {enabled: false, min_m: [-10, -10, -10], max_m: [10, 10, 10]}   # pass-through box, cloud frame
voxel: {enabled: true, leaf_size_m: 0.005}    # unorganized clouds only (organized keep every pixel)
plane:
  iterations: 60              # RANSAC hypotheses, scored on max_samples random points
  max_samples: 1500
  distance_threshold_m: 0.01  # inlier band; refined by least squares with a shrinking band
  min_inlier_fraction: 0.05   # fewer inliers: "no plane"
  normal_toward: auto         # sensor (organized default) | objects (unorganized default) | auto
above: {min_height_m: 0.01, max_height_m: 0.40}
outliers: {enabled: true, window_px: 1, mean_k: 8, radius_m: 0.02, std_mul: 3.0}
color:
  mode: auto                  # auto: H-S histogram peak | range: use `range` | none: largest object
  range: "0:10,100:255,50:255"  # H1:H2,S1:S2,V1:V2 in OpenCV units; H1 > H2 wraps (red: 170:10)
  min_saturation: 90          # auto: voters must be this saturated and bright
  min_value: 40
  hue_bin: 6
  sat_bin: 32
  hue_halfwidth: 10           # auto: chosen hue range is peak +- this
mask: {median_ksize: 5, open_ksize: 3, close_ksize: 7}
cluster: {tolerance_m: 0.02, window_px: 1, min_points: 30, max_points: 1000000}
target: {ambiguity_ratio: 0.9, min_points: 30}   # add hint_m: [x, y, z] to pick the nearest candidate
grow: {enabled: true, tolerance_m: 0.01, window_px: 1, conflict_saturation: 100, min_height_m: 0.004, baseline_px: 5, concave_ratio: 0.2}
center: {edge_percentile: 0.02, grasp_height_fraction: 0.5}
