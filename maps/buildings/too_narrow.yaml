image: too_narrow.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
tsd:
  name: too_narrow
  description: "two rooms joined by a 0.45 m gap the box cannot pass"
  task:
    box_start: [2.0, 2.0]
    goal: [7.0, 2.0]
