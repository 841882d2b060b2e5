%YAML:1.0
# vins template for a global-shutter camera hardware-triggered by (or triggering) a separate
# industrial IMU, the setup of EuRoC's sensor head (an MT9V034 camera and an ADIS16448 IMU,
# triggered together): the best case for vins. A starting point, not a calibration: every value
# marked CALIBRATE belongs to your rig. Best: calibrate with Kalibr and convert
# (docs/own_sensor.md: vins_config_from_kalibr writes all of this file's keys). Check the result
# with `vins_config_check`.

#common parameters
imu_topic: "/imu0"               # CALIBRATE: your IMU driver's sensor_msgs/Imu topic
image_topic: "/cam0/image_raw"   # CALIBRATE: your camera driver's mono8 topic
output_path: "/tmp/vins_output/"

#camera calibration: Kalibr pinhole-radtan (normal lens; a fisheye: pinhole-equi ->
# KANNALA_BRANDT, see config/fisheye_example/). CALIBRATE all of it; the numbers are EuRoC
# cam0's (mav0/cam0/sensor.yaml), a 752x480 camera with a 2.1 mm lens.
model_type: PINHOLE
camera_name: "cam0"
image_width: 752
image_height: 480
distortion_parameters:
   k1: -0.28340811      # CALIBRATE (Kalibr distortion_coeffs[0])
   k2: 0.07395907       # CALIBRATE (distortion_coeffs[1])
   p1: 0.00019359       # CALIBRATE (distortion_coeffs[2])
   p2: 1.76187114e-05   # CALIBRATE (distortion_coeffs[3])
projection_parameters:
   fx: 458.654          # CALIBRATE (Kalibr intrinsics[0])
   fy: 457.296          # CALIBRATE (intrinsics[1])
   cx: 367.215          # CALIBRATE (intrinsics[2])
   cy: 248.375          # CALIBRATE (intrinsics[3])

# Extrinsic between IMU (body) and camera. CALIBRATE: Kalibr's T_cam_imu inverted
# (vins_config_from_kalibr does it); the numbers are EuRoC's (T_BS of mav0/cam0/sensor.yaml).
# With a well-excited Kalibr calibration keep estimate_extrinsic 0; 1 refines it online.
estimate_extrinsic: 0
# Rotation from camera frame to IMU frame, imu^R_cam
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
#noise density x sqrt(2 x rate), random walk x sqrt(rate), times vins_config_from_kalibr's
#default safety factor 2. CALIBRATE: your IMU's four densities (Allan variance or datasheet) and
#rate, converted with vins_config_from_kalibr. These are EuRoC's ADIS16448 at 200 Hz
#(mav0/imu0/sensor.yaml):
acc_n: 0.08             # accelerometer_noise_density 2.0e-3 m/s^2/sqrt(Hz) x sqrt(400) x 2
gyr_n: 0.0067872        # gyroscope_noise_density 1.6968e-4 rad/s/sqrt(Hz) x sqrt(400) x 2
acc_w: 0.0848528        # accelerometer_random_walk 3.0e-3 m/s^3/sqrt(Hz) x sqrt(200) x 2
gyr_w: 0.000548517      # gyroscope_random_walk 1.9393e-5 rad/s^2/sqrt(Hz) x sqrt(200) x 2
g_norm: 9.81            # CALIBRATE: your local gravity [m/s^2]

#loop closure parameters
loop_closure: 1                  # detect loops and optimize the pose graph
load_previous_pose_graph: 0      # load the pose graph saved in pose_graph_save_path at start
fast_relocalization: 0           # relocalize the live window against the loaded map
pose_graph_save_path: "/tmp/vins_output/pose_graph/"

#unsynchronization parameters. Hardware triggering leaves only the constant delay between the
#exposure and its stamp (e.g. half the exposure time when the stamp marks its start).
estimate_td: 0          # 1: refine td online (for a rig without hardware triggering)
td: 0.0                 # CALIBRATE: Kalibr's timeshift_cam_imu [s]; image stamp + td = IMU time

#rolling shutter parameters
rolling_shutter: 0      # 0: global shutter, 1: rolling shutter
rolling_shutter_tr: 0   # readout time per frame [s]

#visualization parameters
save_image: 1           # keep keyframe images in the pose graph for the match image
visualize_imu_forward: 0  # publish the IMU-propagated pose for low latency
visualize_camera_size: 0.4  # size of the camera marker in rviz [m]
