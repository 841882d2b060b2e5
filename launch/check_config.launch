<!-- Reads a config as the vins nodes do and prints every parameter; exits non-zero on a bad key.
     roslaunch vins check_config.launch config_path:=/path/to/my_config.yaml -->
<launch>
  <arg name="config_path" default="$(find vins)/config/euroc/euroc_config.yaml"/>
  <node name="vins_config_check" pkg="vins" type="vins_config_check" output="screen"
        required="true" args="$(arg config_path)"/>
</launch>
