<!-- VINS on EuRoC data: the feature tracker and the estimator, as the original's euroc.launch.
     roslaunch vins euroc.launch [config_path:=/path/to/config.yaml]
     then play a EuRoC bag (topics /cam0/image_raw and /imu0).
     pose_graph: loop closure and the 4-DOF pose graph (vins_result_loop.csv in output_path; save
     the map with `rosservice call /pose_graph/save_map`). -->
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

  <node name="pose_graph" pkg="vins" type="pose_graph" output="screen">
    <param name="config_file" type="string" value="$(arg config_path)"/>
    <param name="vins_folder" type="string" value="$(arg vins_path)"/>
    <param name="visualization_shift_x" type="double" value="0"/>
    <param name="visualization_shift_y" type="double" value="0"/>
    <param name="skip_cnt" type="int" value="0"/>
    <param name="skip_dis" type="double" value="0"/>
  </node>
</launch>
