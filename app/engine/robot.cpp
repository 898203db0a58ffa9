// See robot.h.
#include "app/engine/robot.h"

#include "app/log/mcap_camera.h"

namespace aumer::app {

std::string device_combination_error(const AumerConfig& config, ClockKind clock) {
  const DeviceSource& source = config.camera_source.source;
  const bool real_board = !config.motor_board.port.is_sim();
  // The first: an integrator who set motor_board.port and not camera.source has the default camera still.
  if (source.is_sim() && real_board)
    return "camera.source is " + source.text() +
           ", a rendered ceiling only the simulated robot has (the default when it is not set), but "
           "motor_board.port is " +
           config.motor_board.port.target +
           ": set camera.source to the robot's camera (v4l2:0, v4l2:/dev/video2, file:recording.avi)";
  // A session log's images (mcap:FILE) drive the simulated robot: the engine re-runs on the logged frames.
  if (source.kind == DeviceSource::Kind::kMcap && real_board)
    return "camera.source: mcap replays a log on the simulated robot; it needs motor_board.port: sim";
  if (clock == ClockKind::kSimulated &&
      (!(source.is_sim() || source.kind == DeviceSource::Kind::kMcap) || real_board))
    return "a simulated clock steps simulated devices only (camera.source: sim or mcap:FILE, "
           "motor_board.port: sim)";
  return {};
}

std::unique_ptr<Robot> Robot::create(const AumerConfig& config, ClockKind clock, std::string& error,
                                     const SimSetup& setup) {
  auto robot = std::make_unique<Robot>();
  const DeviceSource& source = config.camera_source.source;
  error = device_combination_error(config, clock);
  if (!error.empty()) return nullptr;
  const bool replay = source.kind == DeviceSource::Kind::kMcap;
  if (replay) {
    robot->device_camera = make_mcap_camera(source.target, config.camera, clock == ClockKind::kMonotonic);
    if (!robot->device_camera->open(error)) {
      // Named as the other cameras' faults are ("camera mcap:PATH: why"); the reader's error starts with
      // PATH.
      error = "camera mcap:" + (error.rfind(source.target, 0) == 0 ? error : source.target + ": " + error);
      return nullptr;
    }
  }
  if (clock == ClockKind::kSimulated) {
    robot->lockstep = std::make_unique<LockstepRobot>(config, setup);
    robot->board = &robot->lockstep->board();
    robot->camera = replay ? robot->device_camera.get() : &robot->lockstep->camera();
    return robot;
  }
  if (config.motor_board.port.is_sim()) {
    robot->sim = std::make_unique<SimRobot>(config, setup);
    if (!robot->sim->start(error)) {
      error = "simulated robot: " + error;
      return nullptr;
    }
    robot->serial_board = hal::make_serial_motor_board(robot->sim->device(), config.motor_board.baud);
  } else {
    robot->serial_board =
        hal::make_serial_motor_board(config.motor_board.port.target, config.motor_board.baud);
    robot->board_port = config.motor_board.port.text();
  }
  robot->board = robot->serial_board.get();
  if (source.is_sim()) {
    robot->camera = &robot->sim->camera();
  } else if (replay) {
    robot->camera = robot->device_camera.get();
  } else {
    hal::CaptureSettings settings;
    settings.rate_hz = config.camera_source.rate_hz;
    settings.transfer_s = config.camera_source.latency_s;
    settings.exposure = config.camera_source.exposure;
    settings.gain = config.camera_source.gain;
    robot->device_camera = source.kind == DeviceSource::Kind::kV4l2
                               ? hal::make_v4l2_camera(source.target, config.camera, settings)
                               : hal::make_file_camera(source.target, config.camera, settings);
    robot->camera = robot->device_camera.get();
  }
  return robot;
}

std::optional<vision::VehiclePose> Robot::true_pose() const {
  if (sim) return sim->pose();
  if (lockstep) return lockstep->pose();
  return std::nullopt;
}

void Robot::set_line_cut(bool cut) {
  if (sim) sim->set_line_cut(cut);
  if (lockstep) lockstep->board().set_line_cut(cut);
}

std::string Robot::describe_board() const {
  if (sim) return "simulated (firmware on " + sim->device() + ")";
  if (lockstep) return "simulated in lockstep (in-process firmware, simulated clock)";
  return board_port;
}

}  // namespace aumer::app
