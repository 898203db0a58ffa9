// See sim_robot.h.
#include "app/sim/sim_robot.h"

#include <chrono>

namespace aumer::app {

model::OdometryErrors SimSetup::default_errors() {
  model::OdometryErrors errors;
  errors.left_radius_scale = 1.0 - 0.001;
  errors.right_radius_scale = 1.0 + 0.001;
  errors.wheelbase_scale = 1.005;
  errors.slip_fraction_stddev = 0.003;
  errors.encoder_noise_counts = 1.0;
  return errors;
}

SimSetup SimSetup::from(const AumerConfig& config) {
  SimSetup setup;
  setup.camera.rate_hz = config.camera_source.rate_hz;
  setup.camera.latency_s = config.camera_source.latency_s;
  const DeviceSource& source = config.camera_source.source;
  setup.set_look(source.is_sim() && !source.target.empty() ? source.target : "realistic", config);
  return setup;
}

bool SimSetup::set_look(const std::string& look, const AumerConfig& config) {
  const std::optional<sim::CameraLook> chosen = sim::camera_look(look);
  if (!chosen) return false;
  scene = chosen->scene;
  camera.effects = chosen->effects;
  // A webcam's auto-exposure wanders; the clean looks hold still.
  camera.exposure_drift = look == "realistic" ? hal::SimCameraSettings{}.exposure_drift : 0.0;
  camera.look = look;
  scene.runner_spacing_m = config.scene.runner_spacing_m;
  scene.ceiling_above_camera_m = config.scene.ceiling_above_camera_m;
  return true;
}

sim::WorldSettings world_settings(const AumerConfig& config, const SimSetup& setup) {
  sim::WorldSettings world;
  world.drive = config.vehicle.drive_train();
  world.errors = setup.errors;
  world.errors.seed = setup.seed;
  world.start = setup.start;
  world.mount = config.mount;
  world.mount.roll_rad += setup.mount_roll_error_rad;
  return world;
}

namespace {
hal::SimCameraSettings seeded(hal::SimCameraSettings settings, std::uint64_t seed) {
  settings.effects.seed = seed;
  return settings;
}
}  // namespace

SimRobot::SimRobot(const AumerConfig& config, const SimSetup& setup)
    : firmware_(config.motor_board.baud, world_settings(config, setup)),
      camera_(
          config.camera, setup.scene, seeded(setup.camera, setup.seed),
          [this] { return vision::camera_in_world(pose(), mount_); }, setup.seed),
      pose_(setup.start),
      mount_(world_settings(config, setup).mount) {}

SimRobot::~SimRobot() {
  stop();
}

bool SimRobot::start(std::string& error) {
  if (!firmware_.open("", error)) return false;
  stop_ = false;
  firmware_thread_ = std::thread([this] {
    firmware_.run([this] { return stop_.load(); },
                  [this](std::uint64_t) {
                    const sim::World& world = firmware_.port().world();
                    stalls_ = world.stalls();
                    std::lock_guard<std::mutex> lock(pose_mutex_);
                    pose_ = world.true_pose();
                  });
  });
  // The camera exposes its frames on its own clock, like a sensor: rendering never runs on the engine's
  // thread.
  camera_thread_ = std::thread([this] {
    while (!stop_) {
      camera_.capture_until(firmware::monotonic_us());
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  return true;
}

void SimRobot::stop() {
  stop_ = true;
  if (firmware_thread_.joinable()) firmware_thread_.join();
  if (camera_thread_.joinable()) camera_thread_.join();
}

vision::VehiclePose SimRobot::pose() const {
  std::lock_guard<std::mutex> lock(pose_mutex_);
  return pose_;
}

LockstepRobot::LockstepRobot(const AumerConfig& config, const SimSetup& setup)
    : board_(world_settings(config, setup), config.motor_board.baud),
      camera_(
          config.camera, setup.scene, seeded(setup.camera, setup.seed),
          [this] { return board_.world().camera_pose(); }, setup.seed) {
  camera_.render_with([this](std::function<cv::Mat()> job) { return render_thread_.run(std::move(job)); });
}

void LockstepRobot::advance_to(std::uint64_t now_us) {
  // Millisecond by millisecond, so each exposure sees the body where it is at that time.
  for (std::uint64_t t = board_.now_us() + 1000; t <= now_us; t += 1000) {
    board_.advance_to(t);
    camera_.capture_until(t);
  }
  board_.advance_to(now_us);
  camera_.capture_until(now_us);
  camera_.finish_arrived(now_us);  // the step at now_us grabs them: it does not wait for the drawing
}

RenderThread::RenderThread()
    : thread_([this] {
        for (;;) {
          std::packaged_task<cv::Mat()> job;
          {
            std::unique_lock<std::mutex> lock(mutex_);
            wake_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
            if (stop_) return;  // the frames still queued are never grabbed: their camera goes next
            job = std::move(jobs_.front());
            jobs_.pop_front();
          }
          job();  // an exception reaches the grab, through the future
        }
      }) {}

RenderThread::~RenderThread() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  thread_.join();
}

std::shared_future<cv::Mat> RenderThread::run(std::function<cv::Mat()> job) {
  std::packaged_task<cv::Mat()> task(std::move(job));
  std::shared_future<cv::Mat> result = task.get_future().share();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    jobs_.push_back(std::move(task));
  }
  wake_.notify_one();
  return result;
}

}  // namespace aumer::app
