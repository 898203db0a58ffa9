// The simulated robot in simulated time, for tests and benchmarks of the engine: the in-process firmware
// board (the real firmware code, bytes at the line rate), the vehicle body, the rendered camera, and the
// engine.
#pragma once

#include <deque>
#include <string>

#include "app/engine.h"
#include "core/model/drive_train.h"
#include "hal/camera.h"
#include "hal/sim_motor_board.h"

namespace aumer::test {

// The rendered camera with its rendering done ahead of the engine's step (`render_until`), so a measured step
// holds what the engine does with a frame, not what the plant simulation costs to draw it.
class PrerenderedCamera final : public hal::Camera {
 public:
  explicit PrerenderedCamera(hal::SimCamera& inner) : inner_(inner) {}
  void render_until(std::uint64_t now_us) {
    while (auto frame = inner_.grab(now_us))
      ready_.push_back(std::move(*frame));
  }
  bool open(std::string& error) override { return inner_.open(error); }
  void close() override { inner_.close(); }
  std::optional<hal::CameraFrame> grab(std::uint64_t) override {
    if (ready_.empty()) return std::nullopt;
    hal::CameraFrame frame = std::move(ready_.front());
    ready_.pop_front();
    return frame;
  }
  std::string describe() const override { return inner_.describe(); }
  std::string fault() const override { return inner_.fault(); }

 private:
  hal::SimCamera& inner_;
  std::deque<hal::CameraFrame> ready_;
};

struct SimulatedRig {
  SimulatedRig()
      : body(drive, errors),
        camera(config.camera, sim::CeilingScene::corridor(), hal::SimCameraSettings{},
               [this](std::uint64_t) {
                 return hal::camera_pose_for_vehicle(body.x_m(), body.y_m(), body.heading_rad(),
                                                     config.mount);
               }),
        prerendered(camera),
        engine(config, board, prerendered) {}
  // Opens the devices and runs one simulated second (link up, pose known); returns the time reached.
  // `open_error` says why when the engine could not open.
  std::uint64_t settle() {
    std::uint64_t t = 1000;
    if (!engine.open(t, open_error)) return t;
    for (; t < 1000000; t += 10000)
      step_to(t);
    return t;
  }
  std::string open_error;
  void step_to(std::uint64_t t) {
    prerendered.render_until(t);
    engine.step(t);
    move_body();
  }
  // The body follows the wheels of the last step.
  void move_body() {
    auto& d = board.port().drive_train();
    body.step(d.left_angle_rad() - left, d.right_angle_rad() - right);
    left = d.left_angle_rad();
    right = d.right_angle_rad();
  }
  app::AumerConfig config;
  model::DriveTrainParams drive;
  model::OdometryErrors errors;
  hal::SimMotorBoard board{drive};
  model::VehicleBody body;
  hal::SimCamera camera;
  PrerenderedCamera prerendered;
  app::Engine engine;
  double left = 0, right = 0;
};

}  // namespace aumer::test
