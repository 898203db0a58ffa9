# app/: the `aumer` executable: command line, configuration, wiring.
add_library(aumer_app STATIC config.cpp overlay.cpp commands.cpp vp_command.cpp calibrate_command.cpp sim_command.cpp plot_command.cpp)
target_link_libraries(aumer_app PUBLIC aumer_core aumer_hal yaml-cpp nlohmann_json::nlohmann_json)
target_compile_definitions(aumer_app PRIVATE AUMER_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")

add_executable(aumer main.cpp)
target_link_libraries(aumer PRIVATE aumer_app)
set_target_properties(aumer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
