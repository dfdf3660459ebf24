image: many_legs.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
tsd:
  name: many_legs
  description: "a banquet hall, 20 tables with 80 chairs: 400 legs of 4-5 cm"
  task:
    box_start: [0.9, 0.9]
    goal: [15.1, 13.6]
