image: door080.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
tsd:
  name: door080
  description: "two rooms joined by a 0.8 m doorway off their middle line"
  task:
    box_start: [1.5, 1.2]
    goal: [7.5, 3.2]
