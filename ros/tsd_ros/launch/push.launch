<launch>
  <!-- The push node on a real (or simulated) robot: /scan, /odom and /box_pose in, /cmd_vel out. -->
  <arg name="model" default="buildings12"/>
  <arg name="map"/>
  <arg name="goal" doc="X,Y in metres"/>
  <arg name="robot" default="tb3_burger"/>
  <arg name="object" default="box:0.4"/>
  <arg name="twist_stamped" default="false" doc="true for Jazzy-style bringups that expect TwistStamped"/>
  <arg name="max_box_jump" default="0.3"/>
  <node pkg="tsd_ros" type="tsd_push" name="tsd_push" output="screen" required="true">
    <param name="model" value="$(arg model)"/>
    <param name="map" value="$(arg map)"/>
    <param name="goal" value="$(arg goal)"/>
    <param name="robot" value="$(arg robot)"/>
    <param name="object" value="$(arg object)"/>
    <param name="twist_stamped" value="$(arg twist_stamped)"/>
    <param name="max_box_jump" value="$(arg max_box_jump)"/>
  </node>
</launch>
