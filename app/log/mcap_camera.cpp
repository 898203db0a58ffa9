// See mcap_camera.h.
#include "app/log/mcap_camera.h"

#include <unistd.h>

#include <deque>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "app/cli/input_file.h"
#include "app/log/mcap_reader.h"

namespace aumer::app {
namespace {

std::string unbase64(const std::string& text) {
  std::string out;
  out.reserve(text.size() / 4 * 3);
  std::uint32_t acc = 0;
  int bits = 0;
  for (const char c : text) {
    int v = c >= 'A' && c <= 'Z'   ? c - 'A'
            : c >= 'a' && c <= 'z' ? c - 'a' + 26
            : c >= '0' && c <= '9' ? c - '0' + 52
            : c == '+'             ? 62
            : c == '/'             ? 63
                                   : -1;
    if (v < 0) continue;  // padding
    acc = (acc << 6) | static_cast<std::uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((acc >> bits) & 0xFF));
    }
  }
  return out;
}

class McapCamera final : public hal::Camera {
 public:
  McapCamera(std::string path, const vision::CameraIntrinsics& intrinsics, bool from_first_frame)
      : path_(std::move(path)), intrinsics_(intrinsics), from_first_frame_(from_first_frame) {}

  bool open(std::string& error) override {
    if (!frames_.empty()) return true;  // opened already (Robot::create checks the file before the engine)
    // Read a record at a time, the images left in the file until their step comes (researcher tryout: read
    // whole, with a limit of 256 MiB, a session of more than about 3.5 minutes could not be replayed).
    std::vector<McapMessage> messages;
    std::size_t cut_short_at = 0;
    if (!scan_mcap_file(path_, {"/camera/image", "/aumer/vision"}, {"/aumer/vision"}, messages, error,
                        &cut_short_at))
      return false;
    std::uint64_t file_size = 0;
    if (fd_ >= 0) ::close(fd_);
    fd_ = open_input_file(path_, file_size, error);
    if (fd_ < 0) return false;
    // An image and the vision row of the step that received it share the log time.
    std::map<std::uint64_t, nlohmann::json> vision;
    for (const McapMessage& m : messages)
      if (m.topic == "/aumer/vision") vision[m.log_time_ns] = nlohmann::json::parse(m.data, nullptr, false);
    for (const McapMessage& m : messages) {
      if (m.topic != "/camera/image") continue;
      const auto row = vision.find(m.log_time_ns);
      if (row == vision.end() || !row->second.is_object() || !row->second.contains("step_us")) continue;
      frames_.push_back(
          {row->second["step_us"].get<std::uint64_t>(), row->second["capture_us"].get<std::uint64_t>(), m});
    }
    if (frames_.empty()) {
      // A log cut before its first whole chunk of images is that, not an older aumer's (a CLI audit).
      error = cut_short_at ? path_ + ": cut short at byte " + std::to_string(cut_short_at) +
                                 " (its session did not end cleanly) before any /camera/image frame with its "
                                 "/aumer/vision step"
                           : path_ +
                                 ": no /camera/image frames with their /aumer/vision step (a log of an "
                                 "older aumer?)";
      close();
      return false;
    }
    // A log cut short (its session crashed, or lost power) replays up to its last whole chunk, and says so at
    // its end: it is not the whole session (researcher tryout: it ended as "end of the recording" only).
    end_note_ = cut_short_at ? " (the log is cut short at byte " + std::to_string(cut_short_at) + " of " +
                                   std::to_string(file_size) +
                                   ": its session did not end cleanly, so this is not all of it)"
                             : std::string();
    fault_.clear();
    return true;
  }
  void close() override {
    frames_.clear();
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  ~McapCamera() override { close(); }

  std::optional<hal::CameraFrame> grab(std::uint64_t now_us) override {
    if (frames_.empty()) {
      fault_ = "camera mcap:" + path_ + ": end of the recording" + end_note_;
      return std::nullopt;
    }
    // The log's clock and this run's: the same origin when a session is replayed on the simulated clock
    // (then the frames come at exactly the logged steps), not on the real clock, whose origin is the
    // computer's uptime. There every frame was already due, the whole log played in 3.6 s at one frame a
    // step, and its capture stamps read 1559 s old (operator tryout). On the real clock the log is aligned on
    // its first frame, keeping the logged intervals.
    // A log from the real clock replayed on the simulated one (its steps are the recording computer's uptime,
    // hours ahead of a replay that starts at 0: no frame ever came due, operator tryout) is aligned on its
    // first frame too: a simulated-clock log's first frame comes within its first minute.
    constexpr std::int64_t kSimulatedLogStartUs = 60'000'000;
    // There its first capture is put at now and its frame comes after the logged delay: its step at now would
    // put the capture before the replay's origin, below zero, and the pose filter took no frame after it
    // (review). On the real clock the replay's now is the computer's uptime, far from zero.
    if (!offset_us_) {
      const Logged& first = frames_.front();
      if (from_first_frame_)
        offset_us_ = std::int64_t(now_us) - std::int64_t(first.step_us);
      else if (std::int64_t(first.step_us) > std::int64_t(now_us) + kSimulatedLogStartUs)
        offset_us_ = std::int64_t(now_us) - std::int64_t(first.capture_us);
      else
        offset_us_ = 0;
    }
    if (std::int64_t(frames_.front().step_us) + *offset_us_ > std::int64_t(now_us)) return std::nullopt;
    const Logged logged = std::move(frames_.front());
    frames_.pop_front();
    std::string message;
    nlohmann::json image;
    if (read_mcap_data(fd_, logged.image, message)) image = nlohmann::json::parse(message, nullptr, false);
    if (!image.is_object() || !image.contains("data") || !image["data"].is_string()) {
      fault_ = "camera mcap:" + path_ + ": the image logged at byte " +
               std::to_string(logged.image.data_offset) +
               " cannot be read (the file changed since it was opened?)";
      return std::nullopt;
    }
    const std::string encoded = unbase64(image["data"].get<std::string>());
    cv::Mat gray;
    try {  // no bytes, or bytes the decoder asserts on: an image that does not decode, not the console's end
      if (!encoded.empty())
        gray = cv::imdecode(
            cv::Mat(1, static_cast<int>(encoded.size()), CV_8U, const_cast<char*>(encoded.data())),
            cv::IMREAD_GRAYSCALE);
    } catch (const cv::Exception&) {
      gray.release();
    }
    if (gray.empty() || gray.cols != intrinsics_.width || gray.rows != intrinsics_.height) {
      fault_ = "camera mcap:" + path_ + ": a logged image does not decode at the configured size";
      return std::nullopt;
    }
    fault_.clear();  // one bad image is not the log's end (review: it stayed a fault for the rest)
    return hal::CameraFrame{gray, std::uint64_t(std::int64_t(logged.capture_us) + *offset_us_), ++sequence_};
  }
  std::string describe() const override { return "mcap:" + path_ + " (a session log's images)"; }
  std::string fault() const override { return fault_; }

 private:
  struct Logged {
    std::uint64_t step_us, capture_us;
    McapMessage image;  // its place in the file
  };
  std::string path_;
  vision::CameraIntrinsics intrinsics_;
  bool from_first_frame_;
  std::deque<Logged> frames_;
  std::optional<std::int64_t> offset_us_;  // this run's clock minus the log's (see grab)
  std::uint64_t sequence_ = 0;
  std::string fault_;
  std::string end_note_;  // why the recording ends before its session did, or empty
  int fd_ = -1;           // the log, read an image at a time
};

}  // namespace

std::unique_ptr<hal::Camera> make_mcap_camera(const std::string& path,
                                              const vision::CameraIntrinsics& intrinsics,
                                              bool from_first_frame) {
  return std::make_unique<McapCamera>(path, intrinsics, from_first_frame);
}

}  // namespace aumer::app
