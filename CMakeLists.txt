# aumer: vision-guided indoor mobile robot (thesis system and beyond).
cmake_minimum_required(VERSION 3.25)
project(aumer VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(AUMER_WERROR "Treat compiler warnings as errors (CI)" OFF)
option(AUMER_BUILD_TESTS "Build the tests and benchmarks" ON)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wno-missing-field-initializers)
if(AUMER_WERROR)
  add_compile_options(-Werror)
endif()

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d ximgproc)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG QUIET)
find_package(Threads REQUIRED)

# Every include is spelled from the repository root (#include "core/vision/camera_model.h"); each target
# states that include directory itself, and its users get it through the link.

add_subdirectory(core)
add_subdirectory(firmware)
add_subdirectory(hal)
add_subdirectory(app)

# `cmake --install build [--prefix DIR]`: the two programs, and the assets `aumer demo` and a user's first
# config come from (an installed aumer reads PREFIX/share/aumer, not this source tree).
include(GNUInstallDirs)
install(TARGETS aumer aumer-firmware RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY assets/ DESTINATION ${CMAKE_INSTALL_DATADIR}/aumer)
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES firmware/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} RENAME firmware.md)

if(AUMER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
