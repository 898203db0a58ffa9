// Cameras behind one interface (libcamera's model: the USB camera and a virtual camera fed by a frame
// generator are peers). Frames carry the time they were captured; a frame is handed out only once its
// transfer latency has passed.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <optional>
#include <random>
#include <string>

#include "core/sim/ceiling_renderer.h"

namespace aumer::hal {

struct CameraFrame {
  cv::Mat gray;                  // 8-bit, the configured size
  std::uint64_t capture_us = 0;  // when the exposure happened
  std::uint64_t sequence = 0;
  // The size the device or file delivered, when it was another of the same aspect ratio and `gray` was scaled
  // to the configured size (empty otherwise): the intrinsics hold only if that mode is the calibrated field
  // of view scaled, not a crop of it, so the engine says so.
  cv::Size scaled_from;
};

class Camera {
 public:
  virtual ~Camera() = default;
  virtual bool open(std::string& error) = 0;
  virtual void close() = 0;
  // A frame that has arrived by `now_us`, if any (never blocks): the newest, where the backend can tell (the
  // simulated camera drops older ones, as a driver overwrites a buffer the reader has not taken).
  virtual std::optional<CameraFrame> grab(std::uint64_t now_us) = 0;
  virtual std::string describe() const = 0;
  // Why the camera delivers nothing (device gone, end of a recording); empty while it works.
  virtual std::string fault() const { return {}; }
};

struct CaptureSettings {
  double rate_hz = 30.0;
  double transfer_s = 0.033;  // capture stamp = arrival − this (V4L2); files: none
  double exposure = -1.0;     // driver units; < 0: automatic
  double gain = -1.0;         // driver units; < 0: untouched
  bool loop = false;          // files: start again at the end
};

// A V4L2 camera through OpenCV (`device` is an index such as "0" or a path such as /dev/video0). Frames are
// converted to 8-bit gray and must come at the configured size (the driver is asked for it). A device that
// stops delivering is reported by fault() and reopened every second.
std::unique_ptr<Camera> make_v4l2_camera(const std::string& device,
                                         const vision::CameraIntrinsics& intrinsics,
                                         const CaptureSettings& settings);
// A recording: a video file OpenCV can decode, or a folder of images (sorted by name), played at rate_hz.
// Frames of another size with the same aspect ratio are resized to the configured size.
std::unique_ptr<Camera> make_file_camera(const std::string& path, const vision::CameraIntrinsics& intrinsics,
                                         const CaptureSettings& settings);

struct SimCameraSettings {
  double rate_hz = 30.0;
  double latency_s = 0.033;  // capture to delivery: one frame of transfer
  sim::SensorEffects effects = sim::SensorEffects::realistic();
  double exposure_drift = 0.08;    // relative amplitude of the slow auto-exposure wander
  std::string look = "realistic";  // the camera.source look it was built from (sim:clean, sim:lab), as told
};

// Renders the corridor ceiling from the camera pose that `pose_at` gives (the simulated world's
// sim::World::camera_pose). The world's side exposes the frames (capture_until, as a sensor does, on the
// plant's clock and thread); the engine's side only receives them (grab), so drawing the ceiling is never
// part of an engine step.
class SimCamera final : public Camera {
 public:
  using PoseSource = std::function<sim::CameraPoseInWorld()>;
  SimCamera(const vision::CameraIntrinsics& intrinsics, const sim::CeilingScene& scene,
            const SimCameraSettings& settings, PoseSource pose_at, std::uint64_t seed = 1);

  bool open(std::string& error) override;
  void close() override { open_ = false; }
  // The plant's side: renders every frame whose exposure falls at or before `now_us`, at the world's pose
  // now.
  void capture_until(std::uint64_t now_us);
  std::optional<CameraFrame> grab(std::uint64_t now_us) override;
  std::string describe() const override;
  std::string fault() const override { return unplugged_ ? "camera sim: unplugged (fault injection)" : ""; }

  // Where the frames are drawn: by default in capture_until, on its caller's thread. A lockstep simulation
  // may hand the drawing to a worker of its own (`launch` queues a job and returns its radiance to come),
  // so that a frame is drawn while the engine estimates the frame before it (handed off only while an
  // earlier frame is in flight); the sensor effects are then applied on this side when the frame is due
  // (finish_arrived), which shares the work between the two threads. Call before open(); with a launcher,
  // capture_until, finish_arrived and grab must run on one thread (they share the effects' buffers, and
  // finish_arrived waits for a drawing under the lock). The images are the same either way: pose, effects
  // and seed are taken at the exposure on the caller's thread, and the one renderer draws one frame at a
  // time, in order.
  using RenderLauncher = std::function<std::shared_future<cv::Mat>(std::function<cv::Mat()>)>;
  void render_with(RenderLauncher launch) { launch_ = std::move(launch); }
  // Finishes every frame that has arrived by `now_us`, waiting for its drawing (the plant's side, before the
  // engine's step at `now_us`, so that grab does not wait inside the step). Nothing to do without a launcher.
  void finish_arrived(std::uint64_t now_us);
  // Fault injection: an unplugged camera delivers nothing (frames in flight are lost) until plugged back.
  void set_unplugged(bool unplugged) { unplugged_ = unplugged; }
  // Frames that arrived while a newer one did too, before a grab: dropped (grab delivers the newest).
  std::uint64_t dropped_frames() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return dropped_;
  }

 private:
  std::atomic<bool> unplugged_{false};
  mutable std::mutex mutex_;  // capture_until and grab: two threads in the console (no launcher there)
  sim::CeilingRenderer renderer_;
  SimCameraSettings settings_;
  PoseSource pose_at_;
  std::mt19937_64 rng_;
  std::atomic<bool> open_{false};
  std::uint64_t next_capture_us_ = 0, sequence_ = 0, dropped_ = 0;
  double exposure_phase_ = 0.0;
  RenderLauncher launch_;
  struct InFlight {
    CameraFrame frame;
    std::shared_future<cv::Mat> radiance;  // with a launcher: being drawn; frame.gray once finished
    sim::SensorEffects effects;            // the exposure's, for finishing
  };
  std::deque<InFlight> in_flight_;
  std::shared_future<cv::Mat> last_launched_;  // until drawn: the renderer's draw buffers are the worker's
  void finish(InFlight& pending);
  std::uint64_t latency_us() const;
};

}  // namespace aumer::hal
