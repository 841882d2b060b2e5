%YAML:1.0
# vins configuration for the EuRoC MAV dataset (cam0 + imu0). Same keys as VINS-Mono's
# config/euroc/euroc_config.yaml, so a VINS-Mono config works unchanged. Relative paths are
# resolved against this file's folder; a leading "~/" is the home folder.

#common parameters
imu_topic: "/imu0"
image_topic: "/cam0/image_raw"
output_path: "/tmp/vins_output/"

#camera calibration: EuRoC cam0 (MT9M034), from mav0/cam0/sensor.yaml
model_type: PINHOLE
camera_name: camera
image_width: 752
image_height: 480
distortion_parameters:
   k1: -0.28340811
   k2: 0.07395907
   p1: 0.00019359
   p2: 1.76187114e-05
projection_parameters:
   fx: 458.654
   fy: 457.296
   cx: 367.215
   cy: 248.375

# Extrinsic between IMU (body) and camera.
# 0: accurate, use the matrices below as they are; 1: an initial guess, optimized online;
# 2: unknown: calibrated from rotation at start (move with rotation about two axes).
estimate_extrinsic: 0
# Rotation from camera frame to IMU frame, imu^R_cam (T_BS of cam0)
extrinsicRotation: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [0.0148655429818, -0.999880929698, 0.00414029679422,
          0.999557249008, 0.0149672133247, 0.025715529948,
          -0.0257744366974, 0.00375618835797, 0.999660727178]
# Translation from camera frame to IMU frame, imu^T_cam [m]
extrinsicTranslation: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [-0.0216401454975, -0.064676986768, 0.00981073058949]

#feature tracker parameters
max_cnt: 150            # max number of features per image
min_dist: 30            # min distance between two features [px]
freq: 10                # publishing rate of tracking results [Hz]; 0 publishes every image
F_threshold: 1.0        # fundamental-matrix RANSAC threshold [px]
show_track: 1           # publish the tracking image
equalize: 1             # CLAHE equalization, for too dark or too bright images
fisheye: 0              # apply a circular mask (fisheye_mask.jpg) to wide-angle images

#optimization parameters
max_solver_time: 0.04   # max solver time per window [s]
max_num_iterations: 8   # max solver iterations per window
keyframe_parallax: 10.0 # keyframe selection threshold [px at a focal length of 460]

#imu parameters, in the original's discretization (docs/imu_noise.md): acc_n, gyr_n are
#the standard deviations of each sample's white noise, acc_w, gyr_w those of each sample's bias
#increment divided by its dt (so a datasheet random walk sigma becomes sigma / sqrt(dt)).
acc_n: 0.08             # accelerometer measurement noise [m/s^2/sqrt(Hz)] (the original's value)
gyr_n: 0.004            # gyroscope measurement noise [rad/s/sqrt(Hz)] (the original's value)
# The bias walks are EuRoC's ADIS16448 (sensor.yaml: 3.0e-3, 1.9393e-5) over sqrt(0.005 s). The
# original's 0.00004 and 2.0e-6 hold the biases 1000 and 100 times steadier than the sensor's, and
# its tilt then follows the wandering accelerometer bias while the window claims it known.
acc_w: 0.042            # accelerometer bias random walk [m/s^3/sqrt(Hz)] (the original: 0.00004)
gyr_w: 2.7e-4           # gyroscope bias random walk [rad/s^2/sqrt(Hz)] (the original: 2.0e-6)
g_norm: 9.81007         # gravity magnitude [m/s^2]

#loop closure parameters
loop_closure: 1                  # detect loops and optimize the pose graph
load_previous_pose_graph: 0      # load the pose graph saved in pose_graph_save_path at start
fast_relocalization: 0           # relocalize the live window against the loaded map
pose_graph_save_path: "/tmp/vins_output/pose_graph/"

#unsynchronization parameters
estimate_td: 0          # estimate the camera-IMU time offset online
td: 0.0                 # initial time offset [s]: image stamp + td = image time on the IMU clock

#rolling shutter parameters
rolling_shutter: 0      # 0: global shutter, 1: rolling shutter
rolling_shutter_tr: 0   # readout time per frame [s], from the sensor's data sheet

#visualization parameters
save_image: 1           # keep keyframe images in the pose graph for the match image
visualize_imu_forward: 0  # publish the IMU-propagated pose for low latency
visualize_camera_size: 0.4  # size of the camera marker in rviz [m]
