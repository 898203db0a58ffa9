# app/: the `aumer` executable: command line, configuration, wiring, the engine thread and the console.
find_package(glfw3 3.3 REQUIRED)
find_package(OpenGL REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)

# The build's version, regenerated at every build (a commit changes it without a re-configure).
set(AUMER_VERSION_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/version.cpp)
add_custom_target(aumer_version_source
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DOUT=${AUMER_VERSION_CPP} -P ${CMAKE_CURRENT_SOURCE_DIR}/version/write_version.cmake
  BYPRODUCTS ${AUMER_VERSION_CPP})
add_library(aumer_version STATIC ${AUMER_VERSION_CPP})
add_dependencies(aumer_version aumer_version_source)
target_include_directories(aumer_version PUBLIC ${PROJECT_SOURCE_DIR})

# One library, in rooms: config/ (the schema), engine/ (the step, its loop and clock, the devices of a robot),
# sim/ (the simulated robot and the chapter-7 experiment), log/ (session CSV and MCAP), console/ (the operator's
# input rules, overlays), cli/ (the command line and the one-shot commands).
add_library(aumer_app STATIC
  config/config.cpp
  engine/engine.cpp engine/engine_runner.cpp engine/robot.cpp
  sim/sim_robot.cpp sim/sim_experiment.cpp sim/sim_command.cpp sim/sweep_command.cpp
  log/session_log.cpp log/mcap_writer.cpp log/mcap_reader.cpp log/mcap_camera.cpp
  log/foxglove_server.cpp
  console/console_controller.cpp console/drive_lease.cpp console/input_trickle.cpp console/overlay.cpp
  cli/cli.cpp cli/input_file.cpp cli/commands.cpp cli/vp_command.cpp cli/calibrate_command.cpp cli/plot_command.cpp
  cli/devices_command.cpp)
target_include_directories(aumer_app PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aumer_app PUBLIC aumer_core aumer_hal aumer_version yaml-cpp nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(aumer_app PRIVATE AUMER_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")
# The live view's WebSocket server: websocketpp (libwebsocketpp-dev) on standalone Asio (libasio-dev), both
# header-only.
find_path(WEBSOCKETPP_INCLUDE_DIR websocketpp/server.hpp REQUIRED)
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)
target_include_directories(aumer_app SYSTEM PRIVATE ${WEBSOCKETPP_INCLUDE_DIR} ${ASIO_INCLUDE_DIR})
# websocketpp 0.8 does not compile as C++20 (template-ids in its constructors): its one user is C++17.
set_source_files_properties(log/foxglove_server.cpp PROPERTIES COMPILE_DEFINITIONS
  "ASIO_STANDALONE;_WEBSOCKETPP_CPP11_STL_" COMPILE_OPTIONS "-std=c++17")

# The window (GLFW + Dear ImGui's GLFW and OpenGL3 backends from libimgui-dev) in its own library, so tests of
# the engine and the console logic link without a GL stack.
find_package(X11 REQUIRED)  # which keys are down when the window gets the focus (console/physical_keys.cpp)
add_library(aumer_console_window STATIC console/console_command.cpp console/console_window.cpp
  console/physical_keys.cpp)
target_link_libraries(aumer_console_window PUBLIC aumer_app PkgConfig::IMGUI glfw OpenGL::GL X11::X11
  ${CMAKE_DL_LIBS})

add_executable(aumer cli/main.cpp)
target_link_libraries(aumer PRIVATE aumer_console_window)
set_target_properties(aumer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
