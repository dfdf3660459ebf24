<launch>
  <!-- A rehearsal: the simulated robot, the push node and RViz, on one map. -->
  <arg name="map"/>
  <arg name="start"/>
  <arg name="goal"/>
  <arg name="seed" default="0"/>
  <arg name="model" default="buildings12"/>
  <arg name="robot" default="paper"/>
  <arg name="object" default="box:0.4"/>
  <arg name="mode" default="realtime"/>
  <arg name="rviz" default="true"/>
  <include file="$(find tsd_ros)/launch/sim.launch">
    <arg name="map" value="$(arg map)"/>
    <arg name="start" value="$(arg start)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="robot" value="$(arg robot)"/>
    <arg name="object" value="$(arg object)"/>
    <arg name="mode" value="$(arg mode)"/>
  </include>
  <include file="$(find tsd_ros)/launch/push.launch">
    <arg name="model" value="$(arg model)"/>
    <arg name="map" value="$(arg map)"/>
    <arg name="goal" value="$(arg goal)"/>
    <arg name="robot" value="$(arg robot)"/>
    <arg name="object" value="$(arg object)"/>
  </include>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find tsd_ros)/rviz/tsd.rviz"/>
</launch>
