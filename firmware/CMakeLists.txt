# firmware/: the motor-board program. The portable core (protocol, board) builds for the host and for a
# Cortex-M (see firmware/mcu); the host port links the simulated world (core/sim/world), without OpenCV.
add_library(aumer_firmware STATIC board.cpp)
target_include_directories(aumer_firmware PUBLIC ${PROJECT_SOURCE_DIR})

add_library(aumer_firmware_host STATIC host/sim_port.cpp host/pty_firmware.cpp host/pty_link.cpp
                                       host/line_speed.cpp)
target_link_libraries(aumer_firmware_host PUBLIC aumer_firmware aumer_world)

add_executable(aumer-firmware host/main.cpp)
target_link_libraries(aumer-firmware PRIVATE aumer_firmware_host)
set_target_properties(aumer-firmware PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
