find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(aumer_tests
  camera_model_test.cpp
  ceiling_estimator_test.cpp
  confident_pose_test.cpp
  thesis_estimator_test.cpp
  config_test.cpp
  manhattan_test.cpp
  cli_test.cpp
  cli_robustness_test.cpp
  calibration_test.cpp
  model_test.cpp
  firmware_test.cpp
  motor_board_test.cpp
  control_test.cpp
  console_test.cpp
  session_log_test.cpp
  fault_test.cpp
  engine_test.cpp
  ceiling_renderer_test.cpp
  termios2_support.cpp
)
target_link_libraries(aumer_tests PRIVATE aumer_app aumer_hal GTest::gtest_main)
# The npm reference clients (tests/node/) come from this cache, filled by tools/install-deps.
set(AUMER_NPM_DIR "/var/cache/aumer-npm" CACHE PATH "npm cache holding @mcap/core and @foxglove/*")
target_compile_definitions(aumer_tests PRIVATE AUMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}" AUMER_BUILD_DIR="${PROJECT_BINARY_DIR}" AUMER_BINARY="$<TARGET_FILE:aumer>"
  AUMER_NPM_DIR="${AUMER_NPM_DIR}"
  AUMER_FIRMWARE_BINARY="$<TARGET_FILE:aumer-firmware>")
add_dependencies(aumer_tests aumer aumer-firmware)
gtest_discover_tests(aumer_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-EngineLoad.*")
# Ten simulated minutes at full rate: alone, so its step times are not other tests' load (and theirs not its).
add_test(NAME EngineLoad COMMAND aumer_tests --gtest_filter=EngineLoad.*)
set_tests_properties(EngineLoad PROPERTIES RUN_SERIAL TRUE TIMEOUT 600)

find_package(benchmark REQUIRED)
add_executable(aumer_bench bench/estimator_bench.cpp)
target_link_libraries(aumer_bench PRIVATE aumer_core benchmark::benchmark)
add_executable(aumer_engine_bench bench/engine_bench.cpp)
target_link_libraries(aumer_engine_bench PRIVATE aumer_app benchmark::benchmark)
