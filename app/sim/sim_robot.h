// The simulated AUMER (the embedded default when no hardware is configured), assembled once from the config:
// the world of core/sim/world (drive train, battery, body with imperfect geometry so odometry drifts as in
// §7.3), the real firmware code behind the protocol, and the rendered ceiling camera. Two clocks, two ways to
// carry the bytes:
// - SimRobot, real time (the console): the firmware on a pseudo-terminal (PtyFirmware) on its own thread,
//   the engine talking to it through the serial backend exactly as to a real board; a second thread exposes
//   the camera's frames.
// - LockstepRobot, simulated time (`aumer sim`, `console --headless --clock sim`, the tests): the in-process
//   board (the same firmware code, bytes at the line rate) and camera, advanced by the SimulatedClock.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "app/config/config.h"
#include "core/sim/world.h"
#include "firmware/host/pty_firmware.h"
#include "hal/camera.h"
#include "hal/sim_motor_board.h"

namespace aumer::app {

// The choices of a simulated run beyond the config: odometry errors, start pose, camera effects, scene.
struct SimSetup {
  model::OdometryErrors errors = default_errors();
  vision::VehiclePose start;
  hal::SimCameraSettings camera;
  sim::CeilingScene scene = sim::CeilingScene::corridor();
  std::uint64_t seed = 1;
  // The simulated camera's true roll beyond the config's mount.roll_deg: a bracket the config does not know.
  double mount_roll_error_rad = 0.0;

  // The odometry error model of `aumer sim`'s defaults (0.2 % radius mismatch, 0.5 % wheelbase, 0.3 % slip,
  // 1 count of encoder read jitter).
  static model::OdometryErrors default_errors();
  // From the config: the camera's rate and latency, its look (camera.source: sim, sim:clean, sim:lab), the
  // scene's runner spacing and ceiling distance.
  static SimSetup from(const AumerConfig& config);
  // The simulated camera's look: "realistic" (a corridor with light panels, a webcam's noise, blur, lights
  // and exposure wander), "clean" (the default scene, even light, no sensor effects) or "lab" (the thesis'
  // lab: CeilingScene::thesis_lab(), clean). False for another name.
  bool set_look(const std::string& look, const AumerConfig& config);
};

sim::WorldSettings world_settings(const AumerConfig& config, const SimSetup& setup);

class SimRobot {
 public:
  SimRobot(const AumerConfig& config, const SimSetup& setup);
  ~SimRobot();
  SimRobot(const SimRobot&) = delete;
  SimRobot& operator=(const SimRobot&) = delete;

  // Creates the pty and starts the firmware and camera threads; device() is then the serial device to open.
  bool start(std::string& error);
  void stop();
  const std::string& device() const { return firmware_.device(); }
  vision::VehiclePose pose() const;
  hal::SimCamera& camera() { return camera_; }
  // How often the firmware thread fell behind (its gaps are integrated in 1 ms steps all the same).
  std::uint64_t stalls() const { return stalls_.load(); }
  // Fault injection: the serial line cut (no bytes either way; the board's watchdog stops the wheels).
  void set_line_cut(bool cut) { firmware_.set_line_cut(cut); }

 private:
  firmware::PtyFirmware firmware_;
  hal::SimCamera camera_;
  mutable std::mutex pose_mutex_;
  vision::VehiclePose pose_;
  vision::CameraMount mount_;
  std::atomic<std::uint64_t> stalls_{0};
  std::atomic<bool> stop_{false};
  std::thread firmware_thread_, camera_thread_;
};

// The lockstep camera's drawing thread: jobs run one at a time in the order given, so the renderer's draw
// buffers serve one job at a time (the camera's own thread finishes the frames, with buffers of its own).
// Destroyed before the camera (declared after it), it finishes the job it is on and drops the queued ones.
class RenderThread {
 public:
  RenderThread();
  ~RenderThread();
  RenderThread(const RenderThread&) = delete;
  RenderThread& operator=(const RenderThread&) = delete;
  std::shared_future<cv::Mat> run(std::function<cv::Mat()> job);

 private:
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::packaged_task<cv::Mat()>> jobs_;
  bool stop_ = false;
  std::thread thread_;
};

class LockstepRobot {
 public:
  // The camera draws a frame on a thread of its own (RenderThread) while the engine estimates the one before
  // it (SimCamera::render_with): the same images and results as drawing it at the exposure, in less time
  // when the second core is free (30 Hz at 33 ms latency: 58–62 → 95–102× real time; on a busy host a few
  // per cent slower).
  LockstepRobot(const AumerConfig& config, const SimSetup& setup);
  // Advances the board, the world and the camera to `now_us` (the SimulatedClock's advance).
  void advance_to(std::uint64_t now_us);
  hal::SimMotorBoard& board() { return board_; }
  hal::SimCamera& camera() { return camera_; }
  sim::World& world() { return board_.world(); }
  const sim::World& world() const { return board_.world(); }
  vision::VehiclePose pose() const { return board_.world().true_pose(); }

 private:
  hal::SimMotorBoard board_;
  hal::SimCamera camera_;
  RenderThread render_thread_;
};

}  // namespace aumer::app
