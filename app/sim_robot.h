// The simulated AUMER (the embedded default when no hardware is configured): the real firmware code on a
// pseudo-terminal (PtyFirmware) stepping the drive-train physics of ch. 4 every millisecond on its own
// thread, the vehicle body integrated from the wheels through imperfect geometry (so odometry drifts as in
// §7.3), and the true pose the rendered ceiling camera sees. The engine talks to it through the serial
// backend, exactly as to a real board.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "core/model/drive_train.h"
#include "firmware/host/pty_firmware.h"
#include "hal/camera.h"

namespace aumer::app {

struct TruePose {
  double x_m = 0.0, y_m = 0.0, heading_rad = 0.0;
};

class SimRobot {
 public:
  explicit SimRobot(const model::OdometryErrors& errors = default_errors(), TruePose start = {});
  ~SimRobot();
  SimRobot(const SimRobot&) = delete;
  SimRobot& operator=(const SimRobot&) = delete;

  // Creates the pty and starts the firmware thread; device() is then the serial device to open.
  bool start(std::string& error);
  void stop();
  const std::string& device() const { return firmware_.device(); }
  TruePose pose() const;
  // A camera rendering the corridor ceiling from the body's present pose.
  std::unique_ptr<hal::Camera> make_camera(const vision::CameraIntrinsics& intrinsics,
                                           const vision::CameraMount& mount, const sim::CeilingScene& scene,
                                           const hal::SimCameraSettings& settings);
  // Fault injection: the serial line cut (no bytes either way; the board's watchdog stops the wheels).
  void set_line_cut(bool cut) { firmware_.set_line_cut(cut); }

  // The odometry error model of `aumer sim`'s defaults (0.2 % radius mismatch, 0.5 % wheelbase, 0.3 % slip).
  static model::OdometryErrors default_errors();

 private:
  firmware::PtyFirmware firmware_;
  model::VehicleBody body_;
  mutable std::mutex pose_mutex_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  double previous_left_ = 0.0, previous_right_ = 0.0;
};

}  // namespace aumer::app
