# grasp config with a misspelt key (approach_distance_m is not a key; approach.distance_m is)
arm: right
approach_distance_m: 0.05
