# map config with an infinite leaf size
resolution_m: .inf
max_range_m: 3.0
