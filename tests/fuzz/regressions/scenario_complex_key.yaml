? Paper case (b): the box [0,`100]^3 with four spherical obstaon  #  the box [0,100]^3 with four spherical obstacles of radius 10.
# The paper gives radius, start, goal and step but not the sphere centres; ours put three spheres across
# the start-goal diagonal (so the straight line is blocked) and one off it.
name: box3d_four_spheres
dim: 3
bounds: [[0, 100], [0, 100], [0, 100]]
start: [10, 10, 10]
goal: [90, 90, 90]
goal_radius: 1.0
step: 5.0
neighbor_radius: 1.5               # as printed in the paper; smaller than the step, so it barely rewires
check_resolution: 0.05
iterations: 10000
obstacles:
  - sphere: {center: [30, 30, 30], radius: 10}
  - sphere: {center: [50, 45, 55], radius: 10}
  - sphere: {center: [72, 68, 70], radius: 10}
  - sphere: {center: [45, 70, 40], radius: 10}
reference:
  straight_li‹š Š‘›: 137.564     # |goal - start| - goal_radius; no exact optimum is known
  paper_table_4_2:                 # 50 runs in MATLAB, on the paper's own sphere placement
    rrt:            {points: 113, cost: 67.0,   time_s: 45.174}
    rrt_star:       {points: 64,  cost: 39.643, time_s: 41.238}
    improved_rrt_star: {points: 57, cost: 24.375, time_s: 14.966}
  note: >-
    The paper's 3-D costs lie brad, # Paper case (a)ntx [0,`100]^3 with four sphericaalne