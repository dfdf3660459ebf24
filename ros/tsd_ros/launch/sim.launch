<launch>
  <!-- The simulated robot: tsd's world publishing /scan (LDS-01), /odom, /tf, /box_pose, /clock. -->
  <arg name="map"/>
  <arg name="start" doc="the box's start, X,Y in metres"/>
  <arg name="seed" default="0"/>
  <arg name="robot" default="tb3_burger"/>
  <arg name="object" default="box:0.4"/>
  <arg name="mode" default="realtime" doc="lockstep or realtime"/>
  <param name="/use_sim_time" value="true"/>
  <node pkg="tsd_ros" type="tsd_sim" name="tsd_sim" output="screen" required="true">
    <param name="map" value="$(arg map)"/>
    <param name="start" value="$(arg start)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="robot" value="$(arg robot)"/>
    <param name="object" value="$(arg object)"/>
    <param name="mode" value="$(arg mode)"/>
  </node>
</launch>
