image: corridor_1m.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
tsd:
  name: corridor_1m
  description: "an L corridor 1.0 m wide"
  task:
    box_start: [1.0, 1.0]
    goal: [8.5, 6.2]
