%YAML:1.0
# vins template for an Intel RealSense D435i: the left infrared camera (global shutter) and the
# camera's Bosch BMI055 IMU, through realsense2_camera. A starting point, not a calibration:
# every value marked CALIBRATE differs from unit to unit. Best: calibrate with Kalibr and convert
# (docs/own_sensor.md: vins_config_from_kalibr writes all of this file's keys). Check the result
# with `vins_config_check`.
#
# Driver settings this file assumes (realsense2_camera, ROS 1 rs_camera.launch arguments):
#   enable_infra1:=true infra_width:=640 infra_height:=480 infra_fps:=30
#   enable_gyro:=true enable_accel:=true gyro_fps:=200 accel_fps:=250
#   unite_imu_method:=linear_interpolation   (one sensor_msgs/Imu topic at the gyro's rate)
# and the IR projector off (rosrun dynamic_reconfigure dynparam set /camera/stereo_module
# emitter_enabled 0): its dot pattern moves with the camera and is tracked as if it were scenery.

#common parameters
imu_topic: "/camera/imu"                       # realsense2_camera with unite_imu_method
image_topic: "/camera/infra1/image_rect_raw"   # left infrared camera, mono8, global shutter
output_path: "/tmp/vins_output/"

#camera calibration. CALIBRATE: the factory's intrinsics of your unit are in
# `rostopic echo -n 1 /camera/infra1/camera_info` (K = [fx 0 cx; 0 fy cy]); the numbers below are
# typical of a D435i infrared camera at 640x480. image_rect_raw is already undistorted by the
# factory calibration (camera_info's D is all zeros), hence PINHOLE with zero distortion; Kalibr
# (pinhole-radtan) on these images then finds coefficients near zero.
model_type: PINHOLE
camera_name: "infra1"
image_width: 640
image_height: 480
distortion_parameters:
   k1: 0.0
   k2: 0.0
   p1: 0.0
   p2: 0.0
projection_parameters:
   fx: 385.0             # CALIBRATE
   fy: 385.0             # CALIBRATE
   cx: 320.0             # CALIBRATE
   cy: 240.0             # CALIBRATE

# Extrinsic between IMU (body) and camera. librealsense rotates every IMU sample into the depth
# sensor's frame (x right, y down, z forward), whose origin is the left infrared camera, so the
# rotation is the identity; the translation is the BMI055's offset from that camera, a few
# centimetres at most (`rs-enumerate-devices -c` prints the factory's value). CALIBRATE with
# Kalibr for the best result; until then estimate_extrinsic 1 refines this guess online.
estimate_extrinsic: 1
# Rotation from camera frame to IMU frame, imu^R_cam
extrinsicRotation: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [1.0, 0.0, 0.0,
          0.0, 1.0, 0.0,
          0.0, 0.0, 1.0]
# Translation from camera frame to IMU frame, imu^T_cam [m]
extrinsicTranslation: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [0.0, 0.0, 0.0]

#feature tracker parameters (config/euroc/euroc_config.yaml's)
max_cnt: 150            # max number of features per image
min_dist: 30            # min distance between two features [px]
freq: 10                # publishing rate of tracking results [Hz]; 0 publishes every image
F_threshold: 1.0        # fundamental-matrix RANSAC threshold [px]
show_track: 1           # publish the tracking image
equalize: 1             # CLAHE equalization, for too dark or too bright images
fisheye: 0              # no mask: a normal lens

#optimization parameters (config/euroc/euroc_config.yaml's)
max_solver_time: 0.04   # max solver time per window [s]
max_num_iterations: 8   # max solver iterations per window
keyframe_parallax: 10.0 # keyframe selection threshold [px at a focal length of 460]

#imu parameters, in the estimator's discretization (docs/own_sensor.md, "IMU noise"): white
#noise density x sqrt(2 x 200 Hz), random walk x sqrt(200 Hz), times a safety factor of 4 (a
#consumer MEMS IMU; the accelerometer's 250 Hz samples are interpolated to the gyro's 200 Hz).
#CALIBRATE: measure the four densities of your unit (Allan variance, a few hours at rest) and
#convert them with vins_config_from_kalibr.
acc_n: 0.1177           # BMI055 datasheet: 150 ug/sqrt(Hz) = 1.471e-3 m/s^2/sqrt(Hz); x 20 x 4
gyr_n: 0.01955          # BMI055 datasheet: 0.014 deg/s/sqrt(Hz) = 2.443e-4 rad/s/sqrt(Hz); x 20 x 4
# The datasheet gives no bias random walk: EuRoC's ADIS16448 values (3.0e-3 m/s^3/sqrt(Hz),
# 1.9393e-5 rad/s^2/sqrt(Hz)) stand in, x sqrt(200) x 4. A MEMS IMU of this class usually walks
# more: measure it.
acc_w: 0.1697           # stand-in, see above
gyr_w: 0.001097         # stand-in, see above
g_norm: 9.81            # CALIBRATE: your local gravity [m/s^2] (9.78 to 9.83 on Earth)

#loop closure parameters
loop_closure: 1                  # detect loops and optimize the pose graph
load_previous_pose_graph: 0      # load the pose graph saved in pose_graph_save_path at start
fast_relocalization: 0           # relocalize the live window against the loaded map
pose_graph_save_path: "/tmp/vins_output/pose_graph/"

#unsynchronization parameters. librealsense stamps the IMU samples with the depth sensor's
#hardware clock, as the images; what offset remains between exposure and stamp Kalibr measures
#(timeshift_cam_imu, the same number as td) and estimate_td refines online.
estimate_td: 1          # estimate the camera-IMU time offset online
td: 0.0                 # CALIBRATE: Kalibr's timeshift_cam_imu [s]; image stamp + td = IMU time

#rolling shutter parameters: the infrared cameras have a global shutter (the colour camera does
#not: do not use it with rolling_shutter 0)
rolling_shutter: 0      # 0: global shutter, 1: rolling shutter
rolling_shutter_tr: 0   # readout time per frame [s]

#visualization parameters
save_image: 1           # keep keyframe images in the pose graph for the match image
visualize_imu_forward: 0  # publish the IMU-propagated pose for low latency
visualize_camera_size: 0.4  # size of the camera marker in rviz [m]
