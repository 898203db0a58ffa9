# core/: pure computation (estimation, control, models). No I/O, threads or GUI. One library per room, so that
# what needs no OpenCV links none (the firmware's host build: model + camera geometry + world).
add_library(aumer_model STATIC model/kinematics.cpp model/drive_train.cpp model/speed_loop.cpp)
target_include_directories(aumer_model PUBLIC ${PROJECT_SOURCE_DIR})

# The camera model and the vehicle ↔ camera mount transform (Eigen only).
add_library(aumer_camera STATIC vision/camera_model.cpp)
target_include_directories(aumer_camera PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aumer_camera PUBLIC Eigen3::Eigen)

# The simulated world: drive train, battery, body, true and camera pose.
add_library(aumer_world STATIC sim/world.cpp)
target_link_libraries(aumer_world PUBLIC aumer_model aumer_camera)

add_library(aumer_vision STATIC vision/ceiling_estimator.cpp vision/thesis_estimator.cpp vision/manhattan.cpp vision/gray8.cpp
                                calib/calibration.cpp calib/optics.cpp)
target_link_libraries(aumer_vision PUBLIC aumer_camera opencv_core opencv_imgproc opencv_ximgproc opencv_calib3d)

add_library(aumer_render STATIC sim/ceiling_renderer.cpp sim/checkerboard_renderer.cpp)
target_link_libraries(aumer_render PUBLIC aumer_camera opencv_core opencv_imgproc opencv_imgcodecs)
# The renderer's stages are selects over row arrays; GCC vectorises them only when it may evaluate both arms
# of a select (no floating-point traps: none are enabled here, and results are unchanged), and its reductions
# through OpenMP's simd pragma (-fopenmp-simd: the pragma alone, no OpenMP runtime or threads).
set_source_files_properties(sim/ceiling_renderer.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-fopenmp-simd")

add_library(aumer_control STATIC odometry/odometry.cpp control/pose_tracker.cpp control/navigator.cpp
                                 control/drive_command.cpp control/wheel_monitor.cpp fusion/pose_filter.cpp)
target_link_libraries(aumer_control PUBLIC aumer_model Eigen3::Eigen)

add_library(aumer_core INTERFACE)
target_link_libraries(aumer_core INTERFACE aumer_model aumer_camera aumer_world aumer_vision aumer_render
                                           aumer_control)
