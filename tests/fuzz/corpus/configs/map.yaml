resolution_m: 0.01
max_range_m: 3.0
prob_hit: 0.7
prob_miss: 0.4
clamp_min: 0.12
clamp_max: 0.97
occupancy_threshold: 0.5
exclude_margin_m: 0.01
