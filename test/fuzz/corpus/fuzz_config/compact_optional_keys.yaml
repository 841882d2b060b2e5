%YAML:1.0
imu_topic: "/imu0"
image_topic: "/cam0/image_raw"
output_path: "out/"
model_type: PINHOLE
camera_name: c
image_width: 64
image_height: 48
distortion_parameters: { k1: -0.28, k2: 0.07, p1: 0.0002, p2: 1.7e-05 }
projection_parameters: { fx: 45.8, fy: 45.7, cx: 32.1, cy: 24.3 }
estimate_extrinsic: 1
extrinsicRotation: [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]
extrinsicTranslation: [-0.02, -0.06, 0.01]
max_cnt: 150
min_dist: 30
freq: 0
F_threshold: 1.0
show_track: 0
equalize: 0
fisheye: 0
fisheye_mask: "~/mask.png"
max_solver_time: 0.04
max_num_iterations: 8
keyframe_parallax: 10.0
acc_n: 0.08
gyr_n: 0.004
acc_w: 0.00004
gyr_w: 2.0e-6
g_norm: 9.81
loop_closure: 0
load_previous_pose_graph: 0
fast_relocalization: 1
pose_graph_save_path: "../pg/"
save_image: 0
visualize_imu_forward: 0
visualize_camera_size: 0.4
estimate_td: 1
td: -0.005
rolling_shutter: 1
rolling_shutter_tr: 0.03
window_size: 4
virtual_focal_length: 300
min_depth: 0.2
klt_window: 15
klt_pyramid_levels: 2
skip_cnt: 2
skip_dis: 0.5
