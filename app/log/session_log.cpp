// See session_log.h.
#include "app/log/session_log.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "app/log/foxglove_schemas.h"
#include "app/log/json_text.h"

namespace aumer::app {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
constexpr std::uint64_t kFlushUs = 500000;  // twice a second: a crash loses under a second

const char* kStateSchema = R"({"type":"object","properties":{"t_s":{"type":"number"},"mode":{"type":"string"},
"cmd_v_mps":{"type":"number"},"cmd_omega_radps":{"type":"number"},"pose":{"type":"object"},
"wheels":{"type":"object"},"battery":{"type":"object"}}})";
const char* kVisionSchema = R"({"type":"object","properties":{"t_s":{"type":"number"},"ok":{"type":"boolean"},
"accepted":{"type":"boolean"},"heading_deg":{"type":"number"},"lateral_m":{"type":"number"},"tracked":{"type":"boolean"},
"confidence":{"type":"number"},"ms":{"type":"number"},"error":{"type":"string"}}})";

const char* kEventSchema =
    R"({"type":"object","properties":{"t_s":{"type":"number"},"text":{"type":"string"}}})";

using nlohmann::json;

// Foxglove's time: seconds and nanoseconds since the epoch.
json stamp(std::uint64_t ns) {
  return {{"sec", ns / 1'000'000'000ull}, {"nsec", ns % 1'000'000'000ull}};
}
json vec3(double x, double y, double z) {
  return {{"x", x}, {"y", y}, {"z", z}};
}
json quat(const Eigen::Quaterniond& q) {
  return {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}};
}
json color(double r, double g, double b, double a = 1.0) {
  return {{"r", r}, {"g", g}, {"b", b}, {"a", a}};
}
// The vehicle frame's orientation in F_w: F_w and F_r both have x right, y forward, z up, and the heading is
// counter-clockwise about z (CONVENTIONS.md), so it is a rotation by θ about z.
Eigen::Quaterniond heading_rotation(double heading_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(heading_rad, Eigen::Vector3d::UnitZ()));
}
json pose_json(double x_m, double y_m, double heading_rad) {
  return {{"position", vec3(x_m, y_m, 0.0)}, {"orientation", quat(heading_rotation(heading_rad))}};
}
// The camera frame (OpenCV: x right, y down, z along the optical axis) in F_r. F_r is F_w turned by the
// heading, so this is the camera's rotation in the world at heading 0 (camera yaw = pan): the elevation, the
// pan and the mount's roll as the estimator and the renderer take them.
Eigen::Quaterniond camera_rotation(const vision::CameraMount& mount) {
  return Eigen::Quaterniond(
      vision::camera_rotation_in_world(mount.pan_rad, mount.elevation_rad, mount.roll_rad));
}
std::string base64(const std::vector<unsigned char>& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::uint32_t n = (bytes[i] << 16) | (i + 1 < bytes.size() ? bytes[i + 1] << 8 : 0) |
                            (i + 2 < bytes.size() ? bytes[i + 2] : 0);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[n & 63] : '=';
  }
  return out;
}
// A scene entity with lines only (every array SceneEntity requires, empty).
json line_entity(const std::string& id, const std::string& frame, std::uint64_t ns, const json& points,
                 const json& rgba, double thickness_m) {
  json line = {{"type", 0},  // LINE_STRIP
               {"pose", pose_json(0, 0, 0)},
               {"thickness", thickness_m},
               {"scale_invariant", false},
               {"points", points},
               {"color", rgba},
               {"colors", json::array()},
               {"indices", json::array()}};
  json entity = {{"timestamp", stamp(ns)},
                 {"frame_id", frame},
                 {"id", id},
                 {"lifetime", {{"sec", 0}, {"nsec", 0}}},
                 {"frame_locked", false},
                 {"metadata", json::array()}};
  for (const char* key : {"arrows", "cubes", "spheres", "cylinders", "triangles", "texts", "models"})
    entity[key] = json::array();
  entity["lines"] = json::array({line});
  return entity;
}
json image_points(std::uint64_t ns, int type, const json& points, const json& rgba, double thickness_px) {
  return {{"timestamp", stamp(ns)},
          {"type", type},
          {"points", points},
          {"outline_color", rgba},
          {"outline_colors", json::array()},
          {"fill_color", color(0, 0, 0, 0)},
          {"thickness", thickness_px}};
}
json pixel(double u, double v) {
  return {{"x", u}, {"y", v}};
}

}  // namespace

SessionLog::~SessionLog() {
  close();
}

SessionLogSettings SessionLogSettings::from(const AumerConfig& config) {
  SessionLogSettings settings;
  settings.camera = config.camera;
  settings.mount = config.mount;
  settings.image_every = config.camera_source.log_every;
  settings.png = config.camera_source.log_png;
  return settings;
}

bool SessionLog::open(const std::string& dir, std::string& error, const SessionLogSettings& settings) {
  // One folder a log: opened again, its files and lock stay with the first (review: a second open left the
  // first folder's files open without its lock, and the MCAP writer's tables were the first file's).
  if (csv_ || lock_fd_ >= 0) {
    error = "--log: this session already logs to '" + dir_ + "'";
    return false;
  }
  settings_ = settings;
  dir_ = dir;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  // One session writes to a folder at a time (operator tryout: two consoles with one --log tore each other's
  // rows and made the MCAP unreadable, both saying "ok"), taken before anything there is truncated. The
  // kernel's lock, as the sweep's: a killed session leaves none behind.
  const std::string lock_path = (std::filesystem::path(dir) / ".session.lock").string();
  lock_fd_ = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) {
    error = "--log: cannot write to '" + dir + "' (" + std::strerror(errno) + ")";
    return false;
  }
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    error = "--log: another aumer session is writing to '" + dir + "' (it holds " + lock_path +
            "); stop it, or choose another --log folder";
    ::close(lock_fd_);
    lock_fd_ = -1;
    return false;
  }
  // An earlier session's log is kept (researcher tryout: a second run with the same --log replaced a 3 s
  // session's files without a word). Checked under the lock, so a session that ends meanwhile is seen. A
  // file only: a link or a device put there (/dev/full, a named pipe) is where the user wants the log.
  for (const char* file : {"session.csv", "session.mcap"})
    if (std::error_code missing; std::filesystem::is_regular_file(
            std::filesystem::symlink_status(std::filesystem::path(dir) / file, missing))) {
      error = "--log: '" + dir + "' already holds a session's log (" + file +
              "); choose another --log folder, or move that log away";
      ::close(lock_fd_);
      lock_fd_ = -1;
      return false;
    }
  const std::string csv_path = (std::filesystem::path(dir) / "session.csv").string();
  csv_ = std::fopen(csv_path.c_str(), "w");
  if (ec || !csv_) {
    error = "--log: cannot write to '" + dir + "'";
    return false;
  }
  std::fputs(
      "t_s,mode,cmd_v_mps,cmd_omega_radps,auto_state,cmd_left_radps,cmd_right_radps,left_speed_radps,"
      "right_speed_radps,left_counts,right_counts,battery_v,battery_state,x_m,y_m,heading_deg,sigma_x_m,"
      "sigma_heading_deg,vision_ok,vision_lateral_m,vision_heading_deg,frames,link,reason\n",
      csv_);
  std::fflush(csv_);
  if (!mcap_.open((std::filesystem::path(dir) / "session.mcap").string(), error)) {
    // No log at all rather than a CSV header that a retry would take for a session's log (review).
    std::fclose(csv_);
    csv_ = nullptr;
    std::filesystem::remove(csv_path, ec);
    return false;
  }
  add_channels();
  return true;
}

void SessionLog::open_stream(ChannelWriter& out, const SessionLogSettings& settings) {
  settings_ = settings;
  out_ = &out;
  add_channels();
}

void SessionLog::add_channels() {
  state_channel_ = out_->add_channel("/aumer/state", "aumer.State", kStateSchema);
  vision_channel_ = out_->add_channel("/aumer/vision", "aumer.Vision", kVisionSchema);
  event_channel_ = out_->add_channel("/aumer/events", "aumer.Event", kEventSchema);
  namespace fs = foxglove_schemas;
  image_channel_ = out_->add_channel("/camera/image", "foxglove.CompressedImage", fs::kCompressedImage);
  annotations_channel_ =
      out_->add_channel("/camera/annotations", "foxglove.ImageAnnotations", fs::kImageAnnotations);
  pose_channel_ = out_->add_channel("/pose/estimated", "foxglove.PoseInFrame", fs::kPoseInFrame);
  true_pose_channel_ = out_->add_channel("/pose/true", "foxglove.PoseInFrame", fs::kPoseInFrame);
  tf_channel_ = out_->add_channel("/tf", "foxglove.FrameTransform", fs::kFrameTransform);
  scene_channel_ = out_->add_channel("/scene", "foxglove.SceneUpdate", fs::kSceneUpdate);
  log_channel_ = out_->add_channel("/log", "foxglove.Log", fs::kLog);
}

void SessionLog::write(const EngineSnapshot& s, const std::optional<vision::VehiclePose>& truth) {
  if (!csv_ && out_ == &mcap_) return;
  if (!first_us_) first_us_ = s.now_us;
  const double t_s = (s.now_us - first_us_) * 1e-6;
  const bool vision_ok = s.estimate && s.estimate->ok;
  // A row's vision_ok is the pose's health now: an estimate the filter took, from a frame exposed less than a
  // second ago. The last estimate alone stayed 1 for the whole time a camera was down (operator tryout: 15 s
  // at "end of the recording"), and for a frame the χ² gate had rejected. (The /vision message of each frame
  // still says whether the estimator answered, and now whether the filter took it.)
  const bool vision_fresh = vision_ok && s.estimate_accepted && s.now_us >= s.frame_capture_us &&
                            s.now_us - s.frame_capture_us <= 1000000;
  // Wheel speeds are the board's word, and only while it is speaking: after a cut link the last ones would
  // read as the wheels still turning (CLI review: 2.025 rad/s logged on with the link silent). The counts
  // stay the last known positions.
  const bool speeds_fresh = s.telemetry && s.link == hal::LinkState::kUp;
  const double left = speeds_fresh ? s.telemetry->left_speed_mradps * 1e-3 : NAN;
  const double right = speeds_fresh ? s.telemetry->right_speed_mradps * 1e-3 : NAN;
  // No voltage without fresh telemetry: a 0 read as an empty battery (below 11.3 V) and dipped a plot to 0 V
  // (researcher tryout); NaN in the CSV and null in the MCAP, as the wheel speeds.
  const double battery_v = s.power.known ? s.power.voltage_v : NAN;
  std::string reason = s.reason;
  for (char& c : reason)
    if (c == ',' || c == '\n' || c == '"') c = ';';
  // No csv_ when streaming (open_stream). A short write is remembered: the log is then not the session.
  // One row an instant (t_s, to the millisecond): the shutdown's last snapshot (its "motors off" event) comes
  // at the instant of the step before it, and its row repeated that one (operator tryout: every session.csv
  // ended on a doubled row). Its events are logged as ever.
  const std::uint64_t row_ms = std::uint64_t(std::llround(t_s * 1e3));  // the instant as the row says it
  const bool new_instant = row_ms != last_row_ms_;
  last_row_ms_ = row_ms;
  if (csv_ && new_instant &&
      std::fprintf(
          csv_,
          "%.3f,%s,%.4f,%.5f,%s,%.3f,%.3f,%.3f,%.3f,%d,%d,%.3f,%c,%.5f,%.5f,%.4f,%.5f,%.4f,%d,%.5f,%.4f,"
          "%llu,%s,%s\n",
          t_s, control::to_string(s.mode), s.cmd_v_mps, s.cmd_omega_radps, control::to_string(s.auto_state),
          s.cmd_left_mradps * 1e-3, s.cmd_right_mradps * 1e-3, left, right,
          s.telemetry ? s.telemetry->left_counts : 0, s.telemetry ? s.telemetry->right_counts : 0, battery_v,
          s.power.state, s.pose.x_m, s.pose.y_m, model::reported_heading_deg(s.pose.heading_rad), s.sigma_x_m,
          s.sigma_heading_rad * kRadToDeg, vision_fresh ? 1 : 0, vision_fresh ? s.estimate->lateral_m : NAN,
          vision_fresh ? model::reported_heading_deg(s.estimate->heading_rad) : NAN,
          static_cast<unsigned long long>(s.frames), hal::to_string(s.link), reason.c_str()) < 0)
    csv_failed_ = true;
  // MCAP times are nanoseconds since the Unix epoch (Foxglove shows them as dates): the monotonic step times,
  // shifted once by the wall clock at the first row.
  if (!epoch_offset_ns_) {
    const auto wall_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
    epoch_offset_ns_ = static_cast<std::int64_t>(wall_ns) - static_cast<std::int64_t>(s.now_us * 1000);
  }
  const auto log_ns =
      static_cast<std::uint64_t>(static_cast<std::int64_t>(s.now_us * 1000) + epoch_offset_ns_);
  nlohmann::json state = {
      {"t_s", t_s},
      {"mode", control::to_string(s.mode)},
      {"auto_state", control::to_string(s.auto_state)},
      {"cmd_v_mps", s.cmd_v_mps},
      {"cmd_omega_radps", s.cmd_omega_radps},
      {"pose",
       {{"x_m", s.pose.x_m},
        {"y_m", s.pose.y_m},
        {"heading_deg", model::reported_heading_deg(s.pose.heading_rad)},
        {"sigma_x_m", s.sigma_x_m}}},
      {"wheels",
       {{"cmd_left_radps", s.cmd_left_mradps * 1e-3}, {"cmd_right_radps", s.cmd_right_mradps * 1e-3}}},
      {"battery", {{"voltage_v", battery_v}, {"state", std::string(1, s.power.state)}}},
      {"link", hal::to_string(s.link)},
      {"reason", s.reason}};
  if (s.telemetry) {
    state["wheels"]["left_radps"] = left;
    state["wheels"]["right_radps"] = right;
    state["wheels"]["left_counts"] = s.telemetry->left_counts;
    state["wheels"]["right_counts"] = s.telemetry->right_counts;
  }
  out_->write(state_channel_, log_ns, json_text(state));
  const bool new_frame = s.estimate && s.frame_sequence != last_frame_logged_;
  if (new_frame) {
    last_frame_logged_ = s.frame_sequence;
    // step_us and capture_us: when the engine received the frame and when it was exposed, for a replay
    // (mcap:FILE) to deliver the logged image at the same step.
    nlohmann::json vision = {{"t_s", t_s},
                             {"ok", vision_ok},
                             {"accepted", vision_ok && s.estimate_accepted},  // by the pose filter's gate
                             {"ms", s.estimate_ms},
                             {"step_us", s.now_us},
                             {"capture_us", s.frame_capture_us}};
    if (vision_ok) {
      vision["heading_deg"] = model::reported_heading_deg(s.estimate->heading_rad);
      vision["lateral_m"] = s.estimate->lateral_m;
      vision["tracked"] = s.estimate->tracked;
      vision["confidence"] = s.estimate->confidence;
    } else {
      vision["error"] = s.estimate->error;
    }
    out_->write(vision_channel_, log_ns, json_text(vision));
  }
  // Signed: an event said before the first row (a device that failed to open) is before the session's zero
  // (tryout: the unsigned difference logged it at t_s 18446744073709.5).
  for (const EngineEvent& event : s.events)
    out_->write(event_channel_, log_ns,
                json_text(nlohmann::json{{"t_s", (double(event.t_us) - double(first_us_)) * 1e-6},
                                         {"text", event.text}}));
  for (const EngineEvent& event : s.events) {
    // Refusals and stops are warnings (the operator asked for something that did not happen), and so are the
    // faults: a board lost, silent, restarted or refusing, wheels not following, an input ignored, a camera
    // fault (its events start with "camera " and a source; "camera back" is news, not a warning) or a frozen
    // camera, the board's ("motor board: " and why: a port missing at the start, frames without checks,
    // wheels turning with no command), and the log's own ("session log: ", a disk filling or a write that
    // failed).
    bool warning = false;
    for (const char* phrase :
         {"refused", "stopped", "lost", "no answer", "restarted", "jumped", "do not follow", "ignored",
          "battery empty", "camera down", "camera frozen",
          "camera sim:", "camera v4l2:", "camera file:", "camera mcap:", "motor board: ", "session log: "})
      warning |= event.text.find(phrase) != std::string::npos;
    out_->write(log_channel_, log_ns,
                json_text(json{{"timestamp", stamp(log_ns)},
                               {"level", warning ? 3 : 2},  // foxglove.LogLevel WARNING, INFO
                               {"message", event.text},
                               {"name", "aumer.engine"},
                               {"file", ""},
                               {"line", 0}}));
  }
  write_foxglove(s, truth, log_ns, new_frame);
  if (csv_ && s.now_us - last_flush_us_ >= kFlushUs) {
    last_flush_us_ = s.now_us;
    if (std::fflush(csv_) != 0) csv_failed_ = true;
    mcap_.flush_chunk();
    check_disk(s.now_us);
  }
}

void SessionLog::check_disk(std::uint64_t now_us) {
  if (!warn_) return;
  if (!write_failure_said_ && !write_error().empty()) {
    write_failure_said_ = true;
    warn_("session log: " + write_error() + ": the log is not the whole session from here");
  }
  constexpr std::uint64_t kCheckUs = 5000000;
  const long csv_bytes = csv_ ? std::ftell(csv_) : 0;
  const std::uint64_t written =
      mcap_.bytes_written() + static_cast<std::uint64_t>(csv_bytes > 0 ? csv_bytes : 0);
  if (last_disk_check_us_ == 0) {
    // The rate from the rows on: the header and the schemas, written at the open, are no rate.
    last_disk_check_us_ = now_us;
    bytes_at_disk_check_ = written;
    return;
  }
  if (now_us < last_disk_check_us_ + kCheckUs) return;
  const double rate_bps = double(written - bytes_at_disk_check_) / ((now_us - last_disk_check_us_) * 1e-6);
  last_disk_check_us_ = now_us;
  bytes_at_disk_check_ = written;
  struct statvfs disk {};
  if (::statvfs(dir_.c_str(), &disk) != 0) {
    // The folder removed under the log: the files written on are unlinked, and gone at the close (review).
    if (!folder_gone_said_)
      warn_("session log: " + dir_ + ": " + std::strerror(errno) +
            " (the folder was removed?): what is logged now is lost when the session ends");
    folder_gone_said_ = true;
    return;
  }
  if (rate_bps <= 0) return;
  const double free_bytes = double(disk.f_bavail) * double(disk.f_frsize);
  const double left_s = free_bytes / rate_bps;
  const double limit_s = settings_.low_disk_warning_s;
  const int level = left_s < limit_s / 5 ? 2 : left_s < limit_s ? 1 : 0;
  // Room came back: keyed on the free space, not on what is left at the rate (a camera down for a while
  // lowers the rate, and the warning came again when its frames did: review).
  // Doubled, and by a gigabyte at least (review: a warning at 0 bytes free came again at the first freed).
  if (disk_warning_said_ && free_bytes > std::max(2 * free_at_warning_bytes_, free_at_warning_bytes_ + 1e9))
    disk_warning_said_ = 0;
  if (level <= disk_warning_said_) return;
  disk_warning_said_ = level;
  free_at_warning_bytes_ = free_bytes;
  char left[32], rate[32];
  std::snprintf(left, sizeof left, left_s < 120 ? "%.0f s" : "%.0f min", left_s < 120 ? left_s : left_s / 60);
  std::snprintf(rate, sizeof rate, rate_bps < 1e6 ? "%.0f kB/s" : "%.1f MB/s",
                rate_bps < 1e6 ? rate_bps / 1e3 : rate_bps / 1e6);
  char free_text[32];
  std::snprintf(free_text, sizeof free_text, "%.2f GB", free_bytes / 1e9);
  warn_("session log: " + std::string(free_text) + " free on " + dir_ + ": about " + left +
        " more of this log at its " + rate +
        " (camera.log_every: N keeps every Nth frame; or log to a larger "
        "disk)");
}

SessionLogThread::SessionLogThread(SessionLog& log, bool drop_when_behind, std::size_t capacity)
    : log_(log), drop_when_behind_(drop_when_behind), capacity_(capacity), thread_([this] { run(); }) {}

SessionLogThread::~SessionLogThread() {
  finish();
}

void SessionLogThread::push(const EngineSnapshot& s, const std::optional<vision::VehiclePose>& truth) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (queue_.size() >= capacity_) {
    if (drop_when_behind_) {
      ++dropped_;  // a real-time engine never waits for the disk
      return;
    }
    space_.wait(lock, [this] { return queue_.size() < capacity_; });
  }
  queue_.emplace_back(s, truth);
  ready_.notify_one();
}

void SessionLogThread::finish() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    done_ = true;
  }
  ready_.notify_one();
  if (thread_.joinable()) thread_.join();
}

void SessionLogThread::run() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    ready_.wait(lock, [this] { return done_ || !queue_.empty(); });
    if (queue_.empty()) return;  // done and drained
    decltype(queue_) batch;
    batch.swap(queue_);
    space_.notify_all();
    lock.unlock();
    for (const auto& [s, truth] : batch)
      log_.write(s, truth);
    lock.lock();
  }
}

void SessionLog::close() {
  if (csv_) {
    if (std::fclose(csv_) != 0) csv_failed_ = true;
    csv_ = nullptr;
  }
  mcap_.close();
  if (lock_fd_ >= 0) ::close(lock_fd_);
  lock_fd_ = -1;
}

std::string SessionLog::write_error() const {
  const auto name = [&](const char* file) { return (std::filesystem::path(dir_) / file).string(); };
  if (csv_failed_)
    return name("session.csv") + ": not all of it could be written (a full disk or a lost device)";
  if (mcap_.write_failed())
    return name("session.mcap") + ": not all of it could be written (a full disk or a lost device)";
  return "";
}

void SessionLog::write_foxglove(const EngineSnapshot& s, const std::optional<vision::VehiclePose>& truth,
                                std::uint64_t log_ns, bool new_frame) {
  const vision::CameraIntrinsics& cam = settings_.camera;
  // The image and what the estimator found in it, stamped with the frame's capture time.
  if (new_frame && !s.frame.empty() && frames_seen_++ % settings_.image_every == 0) {
    // Logged at the step that received it (a replay pairs it with that step's /aumer/vision by log time), but
    // its timestamp is the exposure: Foxglove lines images and their annotations up with /tf and the poses by
    // it (researcher tryout: at 0.5 s of latency they were shown half a second, 0.115 m, late).
    const std::uint64_t capture_ns =
        s.frame_capture_us && s.frame_capture_us <= s.now_us
            ? static_cast<std::uint64_t>(static_cast<std::int64_t>(s.frame_capture_us * 1000) +
                                         epoch_offset_ns_)
            : log_ns;
    std::vector<unsigned char> encoded;
    const bool png = settings_.png;
    if (png ? cv::imencode(".png", s.frame, encoded)
            : cv::imencode(".jpg", s.frame, encoded, {cv::IMWRITE_JPEG_QUALITY, 85}))
      out_->write(image_channel_, log_ns,
                  json_text(json{{"timestamp", stamp(capture_ns)},
                                 {"frame_id", "camera"},
                                 {"data", base64(encoded)},
                                 {"format", png ? "png" : "jpeg"}}));
    json points = json::array(), circles = json::array(), texts = json::array();
    if (s.estimate && s.estimate->ok) {
      const vision::PoseEstimate& e = *s.estimate;
      // A runner line a·x + b·y + c = 0 in the level camera's normalised coordinates, turned back into the
      // camera's by the mount's roll, drawn between the image's top and bottom rows through the ideal pinhole
      // (x = (u − cx)/fx): the lens' distortion is not drawn.
      const vision::LevelCamera level(cam, settings_.mount.roll_rad);
      for (const vision::RunnerLine* runner : {&e.left, &e.right}) {
        const Eigen::Vector2d ab = level.camera(runner->line.head<2>());
        const Eigen::Vector3d l(ab.x(), ab.y(), runner->line.z());
        if (std::abs(l.x()) < 1e-9) continue;
        json ends = json::array();
        for (const double v : {0.0, cam.height - 1.0}) {
          const double y = (v - cam.cy) / cam.fy;
          ends.push_back(pixel(cam.cx + cam.fx * (-(l.y() * y + l.z()) / l.x()), v));
        }
        points.push_back(image_points(capture_ns, 4, ends, color(0.1, 0.9, 0.2), 2.0));  // LINE_LIST
      }
      circles.push_back({{"timestamp", stamp(capture_ns)},
                         {"position", pixel(e.vp_px.x(), e.vp_px.y())},
                         {"diameter", 10.0},
                         {"thickness", 2.0},
                         {"fill_color", color(0, 0, 0, 0)},
                         {"outline_color", color(1.0, 0.3, 0.1)}});
      points.push_back(
          image_points(capture_ns, 1,  // POINTS: the hypothetical points of §6.5.3
                       json::array({pixel(e.hypothetical_left_px.x(), e.hypothetical_left_px.y()),
                                    pixel(e.hypothetical_right_px.x(), e.hypothetical_right_px.y())}),
                       color(0.2, 0.5, 1.0), 6.0));
    }
    const std::string caption = s.estimate && s.estimate->ok
                                    ? (s.estimate->tracked ? "narrow search" : "full search")
                                    : s.estimate->error;
    texts.push_back({{"timestamp", stamp(capture_ns)},
                     {"position", pixel(4, 14)},
                     {"text", caption},
                     {"font_size", 12.0},
                     {"text_color", color(1, 1, 1)},
                     {"background_color", color(0, 0, 0, 0.5)}});
    out_->write(annotations_channel_, log_ns,
                json_text(json{{"circles", circles}, {"points", points}, {"texts", texts}}));
  }
  // Poses: the estimate only once there is one (dead reckoning before the first frame is not a pose).
  if (s.pose_known) {
    out_->write(pose_channel_, log_ns,
                json_text(json{{"timestamp", stamp(log_ns)},
                               {"frame_id", "world"},
                               {"pose", pose_json(s.pose.x_m, s.pose.y_m, s.pose.heading_rad)}}));
    out_->write(tf_channel_, log_ns,
                json_text(json{{"timestamp", stamp(log_ns)},
                               {"parent_frame_id", "world"},
                               {"child_frame_id", "base_link"},
                               {"translation", vec3(s.pose.x_m, s.pose.y_m, 0.0)},
                               {"rotation", quat(heading_rotation(s.pose.heading_rad))}}));
  }
  if (truth)
    out_->write(true_pose_channel_, log_ns,
                json_text(json{{"timestamp", stamp(log_ns)},
                               {"frame_id", "world"},
                               {"pose", pose_json(truth->x_m, truth->y_m, truth->heading_rad)}}));
  // The scene, ten times a second: the mount, the target line, the spline being followed; the trail once a
  // second.
  if (last_trail_us_ && s.now_us - last_trail_us_ < 100'000) return;
  last_trail_us_ = s.now_us;
  const Eigen::Vector3d& at = settings_.mount.position_m;
  out_->write(tf_channel_, log_ns,
              json_text(json{{"timestamp", stamp(log_ns)},
                             {"parent_frame_id", "base_link"},
                             {"child_frame_id", "camera"},
                             {"translation", vec3(at.x(), at.y(), at.z())},
                             {"rotation", quat(camera_rotation(settings_.mount))}}));
  json entities = json::array();
  const double y0 = s.pose_known ? s.pose.y_m - 2.0 : -2.0;
  const double x_target = s.tuning.lateral_target_m;
  entities.push_back(line_entity("target", "world", log_ns,
                                 json::array({vec3(x_target, y0, 0.0), vec3(x_target, y0 + 20.0, 0.0)}),
                                 color(0.9, 0.8, 0.1), 0.02));
  // An entity stays in a viewer until replaced or deleted: once there is no spline (a stop, a lost pose),
  // the one shown last is deleted, not left on the map as if still followed.
  json deletions = json::array();
  if (!s.spline_valid && spline_shown_)
    deletions.push_back(json{{"timestamp", stamp(log_ns)}, {"type", 0}, {"id", "spline"}});  // MATCHING_ID
  spline_shown_ = s.spline_valid;
  if (s.spline_valid) {
    json curve = json::array();
    for (int i = 0; i <= 20; ++i) {
      const Eigen::Vector2d p = s.spline.position(i / 20.0);
      curve.push_back(vec3(p.x(), p.y(), 0.0));
    }
    entities.push_back(line_entity("spline", "world", log_ns, curve, color(0.2, 0.6, 1.0), 0.02));
  }
  if (s.pose_known) {
    trail_.emplace_back(s.pose.x_m, s.pose.y_m);
    if (trail_.size() > 3000) trail_.pop_front();  // five minutes
  }
  // The trail once a second, not with every scene: its entity lives until replaced, and sent ten times a
  // second its up to 3000 points were most of a log (tryout: /scene 454 of a 400 s session's 720 MB).
  if (trail_.size() >= 2 && (!last_trail_sent_us_ || s.now_us - last_trail_sent_us_ >= 1'000'000)) {
    last_trail_sent_us_ = s.now_us;
    json path = json::array();
    for (const auto& [x, y] : trail_)
      path.push_back(vec3(x, y, 0.0));
    entities.push_back(line_entity("trail", "world", log_ns, path, color(0.8, 0.3, 0.8), 0.015));
  }
  out_->write(scene_channel_, log_ns, json_text(json{{"deletions", deletions}, {"entities", entities}}));
}

}  // namespace aumer::app
