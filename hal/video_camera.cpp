// Real cameras: V4L2 through OpenCV's capture, and recordings (video files, image folders); see camera.h.
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <vector>

#include "core/vision/gray8.h"
#include "hal/camera.h"

namespace aumer::hal {
namespace {

// 8-bit gray at the configured size; an empty Mat with `error` set when the frame cannot be used.
cv::Mat to_configured_gray(const cv::Mat& frame, const vision::CameraIntrinsics& camera, std::string& error,
                           cv::Size& scaled_from) {
  scaled_from = cv::Size();
  if (frame.empty()) {
    error = "empty frame";
    return {};
  }
  const cv::Mat gray = vision::to_gray8(frame);  // colour, 16 bits or float to 8-bit gray
  if (gray.cols == camera.width && gray.rows == camera.height) return gray;
  // Same aspect ratio: the intrinsics scale with the image, so resizing keeps them valid.
  if (std::abs(double(gray.cols) * camera.height - double(gray.rows) * camera.width) > gray.rows) {
    error = "frame is " + std::to_string(gray.cols) + "x" + std::to_string(gray.rows) + ", the camera is " +
            std::to_string(camera.width) + "x" + std::to_string(camera.height) +
            " (another aspect ratio; camera.width and camera.height)";
    return {};
  }
  cv::Mat resized;
  cv::resize(gray, resized, cv::Size(camera.width, camera.height), 0, 0, cv::INTER_AREA);
  scaled_from = gray.size();
  return resized;
}

// The images a folder recording holds, by their names: png, jpg, pgm, bmp, tif.
bool is_image_name(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".bmp" || ext == ".tif";
}

bool read_file(const std::string& path, std::vector<unsigned char>& bytes) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return false;
  bytes.assign(std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>());
  return !file.bad();
}

// A PNG or JPEG cut short (a frame still being written, a partial copy), said before the decoder sees it:
// libpng printed "libpng error: Read Error" on stderr for every such frame, 294 lines in 10 s beside the
// one event (integrator tryout). A file is cut short when its structure ends before its end marker, not when
// bytes follow that marker (a newline, padding, a camera's metadata trailer: the decoder takes those; and
// searching the bytes for markers mistook trailers and thumbnails for the image's end, review). So both are
// walked: a PNG's chunks by their lengths to IEND; a JPEG's segments by their lengths (an EXIF thumbnail
// inside APP1 is skipped whole), each scan's entropy-coded data to its next marker (an FF there is followed
// by 00, a restart marker or fill), until the end-of-image marker. nullptr when the file is whole.
const char* truncated_png(const std::vector<unsigned char>& bytes) {
  std::size_t at = 8;  // after the signature
  while (at + 12 <= bytes.size()) {
    const std::size_t length = (std::size_t(bytes[at]) << 24) | (std::size_t(bytes[at + 1]) << 16) |
                               (std::size_t(bytes[at + 2]) << 8) | bytes[at + 3];
    if (std::equal(bytes.begin() + at + 4, bytes.begin() + at + 8, "IEND")) return nullptr;
    if (length > bytes.size()) break;
    at += 12 + length;  // length, type, data, CRC
  }
  return "the PNG is truncated (its IEND chunk is missing)";
}

const char* truncated_jpeg(const std::vector<unsigned char>& bytes) {
  const char* const cut = "the JPEG is truncated (it ends before its end-of-image marker)";
  const std::size_t n = bytes.size();
  std::size_t at = 2;  // after SOI
  while (true) {
    while (at < n && bytes[at] == 0xFF && at + 1 < n && bytes[at + 1] == 0xFF)
      ++at;  // fill
    if (at + 1 >= n || bytes[at] != 0xFF) return cut;
    const unsigned char marker = bytes[at + 1];
    at += 2;
    if (marker == 0xD9) return nullptr;                                  // EOI
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;  // no length
    if (at + 2 > n) return cut;
    const std::size_t length = (std::size_t(bytes[at]) << 8) | bytes[at + 1];  // includes its own 2 bytes
    if (length < 2 || at + length > n) return cut;
    at += length;
    if (marker != 0xDA) continue;
    // SOS: entropy-coded data up to the next marker that is not stuffing, a restart or fill.
    while (at + 1 < n && !(bytes[at] == 0xFF && bytes[at + 1] != 0x00 &&
                           !(bytes[at + 1] >= 0xD0 && bytes[at + 1] <= 0xD7) && bytes[at + 1] != 0xFF))
      ++at;
    if (at + 1 >= n) return cut;
  }
}

const char* truncated_image(const std::vector<unsigned char>& bytes) {
  if (bytes.empty()) return "an empty file";  // OpenCV's decoder asserts on no bytes (it aborted the console)
  static const unsigned char kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (bytes.size() >= 8 && std::equal(kPngSignature, kPngSignature + 8, bytes.begin()))
    return truncated_png(bytes);
  if (bytes.size() >= 2 && bytes[0] == 0xFF && bytes[1] == 0xD8) return truncated_jpeg(bytes);
  return nullptr;  // other formats: the decoder decides
}

class V4l2Camera final : public Camera {
 public:
  V4l2Camera(std::string device, const vision::CameraIntrinsics& intrinsics, const CaptureSettings& settings)
      : device_(std::move(device)), intrinsics_(intrinsics), settings_(settings) {}

  bool open(std::string& error) override {
    // An index is at most three digits (the config checks it; a longer one, stoi's overflow, is a path here).
    const bool is_index =
        !device_.empty() && device_.size() <= 3 && std::all_of(device_.begin(), device_.end(), ::isdigit);
    const bool opened =
        is_index ? capture_.open(std::stoi(device_), cv::CAP_V4L2) : capture_.open(device_, cv::CAP_V4L2);
    if (!opened || !capture_.isOpened()) {
      error = "camera v4l2:" + device_ + " cannot be opened (" + why_not_a_capture_device() + ")";
      fault_ = error;
      return false;
    }
    capture_.set(cv::CAP_PROP_FRAME_WIDTH, intrinsics_.width);
    capture_.set(cv::CAP_PROP_FRAME_HEIGHT, intrinsics_.height);
    capture_.set(cv::CAP_PROP_FPS, settings_.rate_hz);
    capture_.set(cv::CAP_PROP_BUFFERSIZE, 1);  // the newest frame, not a queue of old ones
    if (settings_.exposure >= 0) {
      capture_.set(cv::CAP_PROP_AUTO_EXPOSURE, 1);  // V4L2 manual mode
      capture_.set(cv::CAP_PROP_EXPOSURE, settings_.exposure);
    }
    if (settings_.gain >= 0) capture_.set(cv::CAP_PROP_GAIN, settings_.gain);
    fault_.clear();
    open_ = true;
    // A reopened device has 2 s for its first frame, as a new one (review: it was lost again at once).
    last_frame_us_ = 0;
    return true;
  }
  // Why OpenCV could not open the device, as far as the file system tells (integrator tryout: /dev/null and a
  // regular file read "no such device, or busy").
  std::string why_not_a_capture_device() const {
    const bool is_index =
        !device_.empty() && device_.size() <= 3 && std::all_of(device_.begin(), device_.end(), ::isdigit);
    const std::string path = is_index ? "/dev/video" + device_ : device_;
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
      if (errno != ENOENT) return path + ": " + std::strerror(errno);
      std::error_code ec;
      bool any = false;
      for (const auto& entry : std::filesystem::directory_iterator("/dev", ec))
        any |= entry.path().filename().string().rfind("video", 0) == 0;
      return path + " does not exist" + (any ? "" : "; this machine has no /dev/video* device at all");
    }
    if (!S_ISCHR(st.st_mode))
      return path + " is " +
             (S_ISDIR(st.st_mode)   ? "a folder"
              : S_ISREG(st.st_mode) ? "a regular file"
                                    : "not a device") +
             ", not a V4L2 camera";
    constexpr unsigned kVideo4LinuxMajor = 81;  // Linux's devices.txt
    if (major(st.st_rdev) != kVideo4LinuxMajor) return path + " is a device, but not a V4L2 camera";
    if (::access(path.c_str(), R_OK | W_OK) != 0)
      return path + ": " + std::strerror(errno) + " (is the user in the video group?)";
    return "not a V4L2 capture device, or busy";
  }
  void close() override {
    capture_.release();
    open_ = false;
  }

  std::optional<CameraFrame> grab(std::uint64_t now_us) override {
    if (!open_) {
      // Unplugged or never there: try again once a second, without blocking the engine longer than open().
      if (now_us - last_retry_us_ < 1000000) return std::nullopt;
      last_retry_us_ = now_us;
      std::string error;
      if (!open(error)) return std::nullopt;
    }
    std::vector<int> ready;
    std::vector<cv::VideoCapture> streams{capture_};
    try {
      if (!cv::VideoCapture::waitAny(streams, ready, 0) || ready.empty()) {
        if (last_frame_us_ && now_us - last_frame_us_ > 2000000) lose("no frame for 2 s", now_us);
        return std::nullopt;
      }
    } catch (const cv::Exception&) {
      lose("the device stopped answering", now_us);
      return std::nullopt;
    }
    cv::Mat frame;
    if (!capture_.retrieve(frame)) {
      lose("the device returned no image", now_us);
      return std::nullopt;
    }
    std::string error;
    CameraFrame out;
    out.gray = to_configured_gray(frame, intrinsics_, error, out.scaled_from);
    if (out.gray.empty()) {
      fault_ = "camera v4l2:" + device_ + ": " + error;
      return std::nullopt;
    }
    fault_.clear();
    last_frame_us_ = now_us;
    const auto transfer_us = static_cast<std::uint64_t>(settings_.transfer_s * 1e6);
    out.capture_us = now_us > transfer_us ? now_us - transfer_us : 0;
    out.sequence = sequence_++;
    return out;
  }
  std::string describe() const override { return "v4l2:" + device_; }
  std::string fault() const override { return fault_; }

 private:
  void lose(const std::string& why, std::uint64_t now_us) {
    fault_ = "camera v4l2:" + device_ + " lost: " + why;
    capture_.release();
    open_ = false;
    last_retry_us_ = now_us;
  }
  std::string device_;
  vision::CameraIntrinsics intrinsics_;
  CaptureSettings settings_;
  cv::VideoCapture capture_;
  bool open_ = false;
  std::string fault_;
  std::uint64_t last_retry_us_ = 0, last_frame_us_ = 0, sequence_ = 0;
};

class FileCamera final : public Camera {
 public:
  FileCamera(std::string path, const vision::CameraIntrinsics& intrinsics, const CaptureSettings& settings)
      : path_(std::move(path)), intrinsics_(intrinsics), settings_(settings) {}

  bool open(std::string& error) override {
    std::error_code ec;
    images_.clear();
    if (std::filesystem::is_directory(path_, ec)) {
      for (const auto& entry : std::filesystem::directory_iterator(path_, ec)) {
        // Regular files only: opening a FIFO blocks until a writer comes (tryout: the console hung for good).
        std::error_code entry_ec;
        if (!entry.is_regular_file(entry_ec)) continue;
        if (is_image_name(entry.path())) images_.push_back(entry.path().string());
      }
      std::sort(images_.begin(), images_.end());
      if (images_.empty()) {
        return fail("the folder holds no images (png, jpg, pgm, bmp, tif)", error);
      }
    } else if (!std::filesystem::exists(path_, ec)) {
      return fail("no such file or folder", error);
    } else if (!std::filesystem::is_regular_file(path_, ec)) {
      return fail("is not a regular file or a folder (a FIFO, device or socket)", error);
    } else if (is_image_name(path_)) {
      // One image: a recording of one frame, read as a folder's are (integrator tryout: opened as a video, a
      // corrupt one printed FFmpeg's "Invalid PNG signature" and read as "end of the recording").
      images_.push_back(path_);
    } else if (!(video_.open(path_, cv::CAP_FFMPEG) && video_.isOpened()) &&
               !(video_.open(path_, cv::CAP_OPENCV_MJPEG) && video_.isOpened())) {
      // FFmpeg reads what webcams record; OpenCV's own MJPEG reader covers builds without it.
      return fail("not a video OpenCV can decode", error);
    }
    next_ = 0;
    next_due_us_ = 0;
    fault_.clear();
    open_ = true;
    retry_ = false;
    return true;
  }
  void close() override {
    video_.release();
    open_ = false;
    retry_ = false;
  }

  std::optional<CameraFrame> grab(std::uint64_t now_us) override {
    // A recording that could not be opened is tried again every second, as a V4L2 camera is (operator
    // tryout: one created after the console started was never taken up, though the README said so).
    if (!open_ && retry_ && now_us >= last_retry_us_ + 1000000) {
      last_retry_us_ = now_us;
      std::string error;
      open(error);
    }
    if (!open_) return std::nullopt;
    if (next_due_us_ == 0) next_due_us_ = now_us;
    if (now_us < next_due_us_) return std::nullopt;
    next_due_us_ += static_cast<std::uint64_t>(1e6 / settings_.rate_hz);
    if (next_due_us_ < now_us) next_due_us_ = now_us;  // a slow reader skips the backlog, not the frames
    cv::Mat frame;
    std::string source;
    if (!images_.empty()) {
      if (next_ >= images_.size()) {
        if (!settings_.loop) return end();
        next_ = 0;
      }
      source = images_[next_++];
      std::vector<unsigned char> bytes;
      if (!read_file(source, bytes)) return skip(source + ": unreadable image (skipped)");
      if (const char* why = truncated_image(bytes)) return skip(source + ": " + why + " (skipped)");
      try {
        frame = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
      } catch (
          const cv::Exception&) {  // a decoder's assertion is a frame it cannot read, not the console's end
        frame.release();
      }
      if (frame.empty())
        return skip(source + ": cannot decode the image (corrupt, or not an image; skipped)");
    } else {
      source = path_ + " frame " + std::to_string(next_);
      if (!video_.read(frame) || frame.empty()) {
        if (!settings_.loop || next_ == 0) return end();
        video_.set(cv::CAP_PROP_POS_FRAMES, 0);
        next_ = 0;
        if (!video_.read(frame) || frame.empty()) return end();
      }
      ++next_;
    }
    std::string error;
    CameraFrame out;
    out.gray = to_configured_gray(frame, intrinsics_, error, out.scaled_from);
    if (out.gray.empty()) return skip(source + ": " + error);
    fault_.clear();
    out.capture_us = now_us;
    out.sequence = sequence_++;
    return out;
  }
  std::string describe() const override { return "file:" + path_; }
  std::string fault() const override { return fault_; }

 private:
  // The fault stays set, as the V4L2 camera's does: the engine reads it every step, and a recording that
  // never opened must not read as a healthy camera (tryout: the window showed no fault and the session "ok").
  bool fail(const std::string& why, std::string& error) {
    error = "camera file:" + path_ + ": " + why;
    fault_ = error;
    retry_ = true;
    return false;
  }
  // A frame that cannot be used is skipped; the count and the last reason stay for the end's message (tryout:
  // a folder of frames of the wrong size ended as "end of the recording", the reason overwritten).
  std::optional<CameraFrame> skip(const std::string& why) {
    fault_ = "camera file:" + why;
    ++skipped_;
    last_skip_ = why;
    return std::nullopt;
  }
  std::optional<CameraFrame> end() {
    fault_ = "camera file:" + path_ + ": end of the recording";
    if (skipped_)
      fault_ += " (" + std::to_string(skipped_) + " of " + std::to_string(skipped_ + sequence_) +
                " frames skipped; the last: " + last_skip_ + ")";
    open_ = false;
    return std::nullopt;
  }
  std::string path_;
  vision::CameraIntrinsics intrinsics_;
  CaptureSettings settings_;
  cv::VideoCapture video_;
  std::vector<std::string> images_;
  bool retry_ = false;  // the last open failed: try again every second
  std::uint64_t last_retry_us_ = 0;
  std::size_t next_ = 0, skipped_ = 0;
  std::string last_skip_;
  bool open_ = false;
  std::string fault_;
  std::uint64_t next_due_us_ = 0, sequence_ = 0;
};

}  // namespace

std::unique_ptr<Camera> make_v4l2_camera(const std::string& device,
                                         const vision::CameraIntrinsics& intrinsics,
                                         const CaptureSettings& settings) {
  return std::make_unique<V4l2Camera>(device, intrinsics, settings);
}

std::unique_ptr<Camera> make_file_camera(const std::string& path, const vision::CameraIntrinsics& intrinsics,
                                         const CaptureSettings& settings) {
  return std::make_unique<FileCamera>(path, intrinsics, settings);
}

}  // namespace aumer::hal
