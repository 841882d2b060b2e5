<!-- rviz with the VINS displays: tracked features, VIO and loop-closed paths, camera pose, window
     and marginalized points, tf.   roslaunch vins vins_rviz.launch -->
<launch>
  <node name="rvizvisualisation" pkg="rviz" type="rviz" output="log"
        args="-d $(find vins)/launch/vins_rviz.rviz"/>
</launch>
