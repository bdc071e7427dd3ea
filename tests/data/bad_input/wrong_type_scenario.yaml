# a scenario whose iteration budget is a word
name: wrong_type
dim: 2
bounds: [[0, 10], [0, 10]]
start: [1, 1]
goal: [9, 9]
goal_radius: 0.5
step: 0.5
neighbor_radius: 1.5
check_resolution: 0.02
iterations: many
obstacles: []
