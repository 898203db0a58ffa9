// The devices of one robot, chosen by the configuration (real hardware is a configuration change):
// camera.source and motor_board.port. With nothing configured, the simulated AUMER runs — the real firmware
// on a pseudo-terminal behind the serial backend, and the rendered ceiling camera.
#pragma once

#include <memory>
#include <string>

#include "app/config.h"
#include "app/sim_robot.h"
#include "hal/camera.h"
#include "hal/motor_board.h"

namespace aumer::app {

struct Robot {
  std::unique_ptr<SimRobot> sim;  // only with motor_board.port: sim
  std::unique_ptr<hal::MotorBoard> board;
  std::unique_ptr<hal::Camera> camera;

  // Builds (and for the simulation, starts) the devices; nullptr with the reason when it cannot.
  static std::unique_ptr<Robot> create(const AumerConfig& config, std::string& error);
};

}  // namespace aumer::app
