#hal / : devices behind small interfaces, each with a real and a simulated backend.
add_library(aumer_hal STATIC
                protocol_link.cpp serial_motor_board.cpp sim_motor_board.cpp sim_camera.cpp video_camera.cpp
                power_monitor.cpp)
target_link_libraries(aumer_hal PUBLIC aumer_firmware_host aumer_core opencv_videoio)
