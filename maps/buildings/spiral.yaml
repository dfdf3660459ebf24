image: spiral.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
tsd:
  name: spiral
  description: "a square spiral corridor 1.2 m wide"
  task:
    box_start: [1.0, 1.0]
    goal: [3.4, 5.8]
