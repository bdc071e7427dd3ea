# The goal ball lies in a closed ring of four walls: free, yet no path reaches it (plan -> exit 3).
name: enclosed_goal
dim: 2
bounds: [[0, 10], [0, 10]]
start: [1, 1]
goal: [8, 8]
goal_radius: 0.3
step: 0.5
neighbor_radius: 1.5
check_resolution: 0.02
iterations: 1500
obstacles:
  - polygon: [[6.5, 6.5], [7, 6.5], [7, 9.5], [6.5, 9.5]]
  - polygon: [[9, 6.5], [9.5, 6.5], [9.5, 9.5], [9, 9.5]]
  - polygon: [[6.5, 6.5], [9.5, 6.5], [9.5, 7], [6.5, 7]]
  - polygon: [[6.5, 9], [9.5, 9], [9.5, 9.5], [6.5, 9.5]]
