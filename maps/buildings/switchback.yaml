image: switchback.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
tsd:
  name: switchback
  description: "a switchback of 1.2 m corridors with four 180-degree turns"
  task:
    box_start: [1.0, 1.0]
    goal: [1.3, 7.0]
