<!-- trg_planner_node with the planner's parameters from config/default.yaml (docs/ros.md).

     The node lives in the build tree's generated ROS package trg_ros:
       ROS_PACKAGE_PATH=$PWD/build/ros:$ROS_PACKAGE_PATH roslaunch ros/launch/trg_planner.launch
     Arguments override the YAML; topics are remapped with the *_topic arguments.
     zones: a YAML file of zone parameters (keep_out: [F.geojson], allowed_area: [...],
     avoid: ["F.geojson:FACTOR"], avoid_factor: 1.0 for the avoid topic), see docs/ros.md.
     cloud_file: a GeoTIFF, PCD or PLY that trg_publish_cloud publishes on map_topic (latched),
     to try the node without a robot; cloud_resolution its cell size (0: the file's). -->
<launch>
  <arg name="config" default="$(dirname)/../../config/default.yaml"/>
  <arg name="frame_id" default="map"/>
  <arg name="map_is_local" default="false"/>
  <arg name="map_resolution" default="0.1"/>
  <arg name="min_points" default="1"/>
  <arg name="replan_period" default="0.5"/>
  <arg name="replan_distance" default="1.5"/>
  <arg name="map_topic" default="map_cloud"/>
  <arg name="odom_topic" default="odom"/>
  <arg name="pose_topic" default="pose"/>
  <arg name="goal_topic" default="/move_base_simple/goal"/>
  <arg name="rviz" default="false"/>
  <arg name="zones" default=""/>
  <arg name="cloud_file" default=""/>
  <arg name="cloud_resolution" default="0.0"/>

  <node pkg="trg_ros" type="trg_planner_node" name="trg_planner" output="screen" required="true">
    <!-- r_robot, r_exp, h_max, gamma, safety_factor, ... as ~r_robot, ~r_exp, ... -->
    <rosparam command="load" file="$(arg config)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
    <param name="map_is_local" value="$(arg map_is_local)"/>
    <param name="map_resolution" value="$(arg map_resolution)"/>
    <param name="min_points" value="$(arg min_points)"/>
    <param name="replan_period" value="$(arg replan_period)"/>
    <param name="replan_distance" value="$(arg replan_distance)"/>
    <param name="goal_topic" value="$(arg goal_topic)"/>
    <rosparam if="$(eval arg('zones') != '')" command="load" file="$(arg zones)"/>
    <remap from="map_cloud" to="$(arg map_topic)"/>
    <remap from="odom" to="$(arg odom_topic)"/>
    <remap from="pose" to="$(arg pose_topic)"/>
  </node>

  <node if="$(eval arg('cloud_file') != '')" pkg="trg_ros" type="trg_publish_cloud" name="trg_publish_cloud"
        output="screen">
    <param name="file" value="$(arg cloud_file)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
    <param name="resolution" value="$(arg cloud_resolution)"/>
    <remap from="map_cloud" to="$(arg map_topic)"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(dirname)/../rviz/trg.rviz"/>
</launch>
