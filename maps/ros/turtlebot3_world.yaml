image: turtlebot3_world.pgm
resolution: 0.050000
origin: [-10.000000, -10.000000, 0.000000]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
# tsd's own section (ROS's map_server reads only the keys above and ignores this one).
tsd:
  name: turtlebot3_world
  description: "TurtleBot3 world, SLAM occupancy grid: hexagonal arena about 5.5 m across, nine pillars"
  task:
    box_start: [-2.0, 0.0]
    goal: [0.0, 2.0]
