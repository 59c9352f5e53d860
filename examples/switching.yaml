# A switching graph over the letter's team: two graphs, each without a
# spanning tree rooted at the leader alone, that alternate every 0.5 s;
# their union (leader -> 1 -> 2 -> 3 -> 4 -> 1) has one: jointly connected.
# The letter's theorems cover a fixed graph only (drake-el check says so).
#   drake-el check examples/switching.yaml
#   drake-el simulate examples/switching.yaml --output results/switching
t_final: 10.0
graph:
  schedule:
    # 1 -> 2 and 3 -> 4, leader pins 1: followers 3 and 4 hear no one who hears the leader
    - start: 0.0
      adjacency: [[0, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 1, 0]]
      pinning: [1, 0, 0, 0]
    # 2 -> 3 and 4 -> 1, no pinning: no follower hears the leader
    - start: 0.5
      adjacency: [[0, 0, 0, 1], [0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0]]
      pinning: [0, 0, 0, 0]
  schedule_period: 1.0   # the cycle repeats: 0.5 s in each graph
trigger: {mode: periodic}
