image: door_turn.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
tsd:
  name: door_turn
  description: "a room, a 0.8 m door, a 1.5 m corridor turning right after it"
  task:
    box_start: [2.0, 1.5]
    goal: [10.5, 5.05]
