# core/: pure computation (estimation, control, models). No I/O, threads or GUI.
add_library(aumer_core STATIC
  vision/camera_model.cpp
  vision/ceiling_estimator.cpp
  vision/thesis_estimator.cpp
  vision/manhattan.cpp
  sim/ceiling_renderer.cpp
  sim/checkerboard_renderer.cpp
  calib/calibration.cpp
  calib/optics.cpp
  model/kinematics.cpp
  model/drive_train.cpp
  model/speed_loop.cpp
  odometry/odometry.cpp
  control/pose_tracker.cpp
  control/navigator.cpp
  control/drive_command.cpp
  fusion/pose_filter.cpp
)
target_link_libraries(aumer_core PUBLIC Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs opencv_ximgproc opencv_calib3d)
