// The devices of one robot, chosen by the configuration (real hardware is a configuration change):
// camera.source and motor_board.port. With nothing configured, the simulated AUMER runs: in real time the
// real firmware on a pseudo-terminal behind the serial backend and the rendered ceiling camera (SimRobot); on
// a simulated clock the same firmware and camera in lockstep with the world (LockstepRobot).
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "app/config/config.h"
#include "app/sim/sim_robot.h"
#include "hal/camera.h"
#include "hal/motor_board.h"

namespace aumer::app {

enum class ClockKind { kMonotonic, kSimulated };

// A camera and a motor board the configuration pairs but no robot has (the rendered ceiling camera with a
// real board, a replay on a real board, a simulated clock with real devices): the reason, naming the keys and
// what to set; empty when they go together. A configuration error, found before any device is opened.
std::string device_combination_error(const AumerConfig& config, ClockKind clock);

struct Robot {
  std::unique_ptr<SimRobot> sim;            // real-time simulation (motor_board.port: sim)
  std::unique_ptr<LockstepRobot> lockstep;  // simulated time
  std::unique_ptr<hal::MotorBoard> serial_board;
  std::unique_ptr<hal::Camera> device_camera;
  hal::MotorBoard* board = nullptr;
  hal::Camera* camera = nullptr;
  std::string board_port;

  // Builds (and for the real-time simulation, starts) the devices; nullptr with the reason when it cannot.
  // A simulated clock needs simulated devices (nothing else can be stepped).
  static std::unique_ptr<Robot> create(const AumerConfig& config, ClockKind clock, std::string& error,
                                       const SimSetup& setup);
  static std::unique_ptr<Robot> create(const AumerConfig& config, ClockKind clock, std::string& error) {
    return create(config, clock, error, SimSetup::from(config));
  }
  bool simulated() const { return sim || lockstep; }
  // The true pose, in simulation.
  std::optional<vision::VehiclePose> true_pose() const;
  // Fault injection, in simulation: the serial line cut.
  void set_line_cut(bool cut);
  std::string describe_board() const;
};

}  // namespace aumer::app
