// The session log (`--log DIR`, CONVENTIONS.md): DIR/session.csv, one row per control step with the thesis'
// data (timestamps, wheel speeds, encoder counts, pose metrics) for PlotJuggler, and DIR/session.mcap for
// Foxglove: the state channel (for plots) and Foxglove's own schemas, JSON-encoded — the camera image
// (foxglove.CompressedImage, JPEG), the estimated and true poses (foxglove.PoseInFrame), world → base_link →
// camera (foxglove.FrameTransform), the target line, spline and trail (foxglove.SceneUpdate), the runners,
// the vanishing point and the hypothetical points (foxglove.ImageAnnotations) and the events (foxglove.Log).
// assets/foxglove/aumer-layout.json draws them. Both files are flushed at least once a second: a crash loses
// at most the last.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "app/engine/engine.h"
#include "app/log/mcap_writer.h"

namespace aumer::app {

// What the log draws with: the camera (pixels of the annotations), its mount (the base_link → camera
// transform) and the image decimation (camera.log_every).
struct SessionLogSettings {
  vision::CameraIntrinsics camera;
  vision::CameraMount mount;
  int image_every = 1;
  bool png = false;  // camera.log_png: lossless, for a replay that sees the very frames
  // A warning when the disk holds less than this much more logging at the log's present rate (session
  // time), and again under a fifth of it.
  double low_disk_warning_s = 600;
  static SessionLogSettings from(const AumerConfig& config);
};

class SessionLog {
 public:
  ~SessionLog();
  bool open(const std::string& dir, std::string& error, const SessionLogSettings& settings = {});
  // The same messages to `out` (the live view) and no files.
  void open_stream(ChannelWriter& out, const SessionLogSettings& settings);
  // `truth`: the simulated robot's true pose at the snapshot (none on a real robot).
  void write(const EngineSnapshot& s, const std::optional<vision::VehiclePose>& truth = std::nullopt);
  void close();
  // After close: empty, or which file could not be written in full and why. The log is then not the session.
  std::string write_error() const;
  // Called on the writing thread, during the session, with what the operator should know before the end: a
  // write that failed (the log is not the whole session from there), the disk filling (see
  // SessionLogSettings::low_disk_warning_s), the folder removed. Each said once; the disk's again once the
  // free space has doubled (and grown by a GB). Why: a log grows about 2.4 GB an hour with every camera frame
  // (README), and a full disk was said only when the session ended.
  void set_warning_handler(std::function<void(const std::string&)> handler) { warn_ = std::move(handler); }

 private:
  void add_channels();
  void check_disk(std::uint64_t now_us);
  void write_foxglove(const EngineSnapshot& s, const std::optional<vision::VehiclePose>& truth,
                      std::uint64_t log_ns, bool new_frame);
  std::FILE* csv_ = nullptr;
  int lock_fd_ = -1;  // DIR/.session.lock, held while the session writes there
  bool csv_failed_ = false;
  std::string dir_;
  McapWriter mcap_;
  ChannelWriter* out_ = &mcap_;
  SessionLogSettings settings_;
  std::uint16_t state_channel_ = 0, vision_channel_ = 0, event_channel_ = 0;
  std::uint16_t image_channel_ = 0, annotations_channel_ = 0, pose_channel_ = 0, true_pose_channel_ = 0,
                tf_channel_ = 0, scene_channel_ = 0, log_channel_ = 0;
  std::uint64_t first_us_ = 0, last_flush_us_ = 0, last_frame_logged_ = ~0ull, frames_seen_ = 0;
  std::uint64_t last_row_ms_ = ~0ull;  // the instant (t_s, ms) of the last CSV row
  std::uint64_t last_trail_us_ = 0;
  std::uint64_t last_trail_sent_us_ = 0;         // the trail entity: once a second (it persists in a viewer)
  bool spline_shown_ = false;                    // a spline entity was sent and not deleted since
  std::deque<std::pair<double, double>> trail_;  // the estimated path, x_m and y_m, a point each 0.1 s
  std::int64_t epoch_offset_ns_ = 0;
  std::function<void(const std::string&)> warn_;
  bool write_failure_said_ = false;
  int disk_warning_said_ = 0;  // 0 none, 1 under low_disk_warning_s, 2 under a fifth of it
  double free_at_warning_bytes_ = 0;
  bool folder_gone_said_ = false;
  std::uint64_t last_disk_check_us_ = 0, bytes_at_disk_check_ = 0;
};

// Writes a SessionLog from its own thread (PX4's logger): the engine's loop only queues a copy of each
// snapshot. Behind a real-time engine a full queue drops rows (counted) rather than delay a step; on a
// simulated clock it waits, so a simulated run's log is complete.
class SessionLogThread {
 public:
  static constexpr std::size_t kCapacity = 4096;  // 41 s at 100 Hz
  // `capacity`: snapshots queued before dropping (or waiting); the live view keeps it short, so what a viewer
  // sees is never far behind.
  SessionLogThread(SessionLog& log, bool drop_when_behind, std::size_t capacity = kCapacity);
  ~SessionLogThread();
  void push(const EngineSnapshot& s, const std::optional<vision::VehiclePose>& truth = std::nullopt);
  // Writes what is queued and ends the thread.
  void finish();
  std::uint64_t dropped() const { return dropped_.load(); }

 private:
  void run();
  SessionLog& log_;
  const bool drop_when_behind_;
  const std::size_t capacity_;
  std::mutex mutex_;
  std::condition_variable ready_, space_;
  std::deque<std::pair<EngineSnapshot, std::optional<vision::VehiclePose>>> queue_;
  bool done_ = false;
  std::atomic<std::uint64_t> dropped_{0};
  std::thread thread_;
};

}  // namespace aumer::app
