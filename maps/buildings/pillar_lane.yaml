image: pillar_lane.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
tsd:
  name: pillar_lane
  description: "a hall with three rows of pillars; the box goes along a 0.8 m lane"
  task:
    box_start: [0.8, 2.35]
    goal: [9.6, 2.1]
