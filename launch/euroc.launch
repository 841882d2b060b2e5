<!-- VINS on EuRoC data: the feature tracker and the estimator, as the original's euroc.launch.
     roslaunch vins euroc.launch [config_path:=/path/to/config.yaml]
     then play a EuRoC bag (topics /cam0/image_raw and /imu0).
     No pose_graph node yet (no loop closure): it will be added here when it exists. -->
<launch>
  <arg name="config_path" default="$(find vins)/config/euroc/euroc_config.yaml"/>
  <arg name="vins_path" default="$(find vins)/"/>

  <node name="feature_tracker" pkg="vins" type="feature_tracker" output="log">
    <param name="config_file" type="string" value="$(arg config_path)"/>
    <param name="vins_folder" type="string" value="$(arg vins_path)"/>
  </node>

  <node name="vins_estimator" pkg="vins" type="vins_estimator" output="screen">
    <param name="config_file" type="string" value="$(arg config_path)"/>
    <param name="vins_folder" type="string" value="$(arg vins_path)"/>
  </node>
</launch>
