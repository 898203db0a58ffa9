// See robot.h.
#include "app/robot.h"

namespace aumer::app {

std::unique_ptr<Robot> Robot::create(const AumerConfig& config, std::string& error) {
  auto robot = std::make_unique<Robot>();
  const CameraSourceConfig& source = config.camera_source;
  if (config.motor_board.port == "sim") {
    robot->sim = std::make_unique<SimRobot>();
    if (!robot->sim->start(error)) {
      error = "simulated robot: " + error;
      return nullptr;
    }
    robot->board = hal::make_serial_motor_board(robot->sim->device(), config.motor_board.baud);
  } else {
    robot->board = hal::make_serial_motor_board(config.motor_board.port, config.motor_board.baud);
  }
  if (source.source == "sim") {
    if (!robot->sim) {
      error = "camera.source: sim renders what the simulated robot sees; it needs motor_board.port: sim";
      return nullptr;
    }
    sim::CeilingScene scene = sim::CeilingScene::corridor();
    scene.runner_spacing_m = config.scene.runner_spacing_m;
    scene.ceiling_above_camera_m = config.scene.ceiling_above_camera_m;
    hal::SimCameraSettings settings;
    settings.rate_hz = source.rate_hz;
    settings.latency_s = source.latency_s;
    robot->camera = robot->sim->make_camera(config.camera, config.mount, scene, settings);
  } else {
    hal::CaptureSettings settings;
    settings.rate_hz = source.rate_hz;
    settings.transfer_s = source.latency_s;
    settings.exposure = source.exposure;
    settings.gain = source.gain;
    const std::string target = source.source.substr(5);  // after "v4l2:" or "file:"
    robot->camera = source.source.rfind("v4l2:", 0) == 0
                        ? hal::make_v4l2_camera(target, config.camera, settings)
                        : hal::make_file_camera(target, config.camera, settings);
  }
  return robot;
}

}  // namespace aumer::app
