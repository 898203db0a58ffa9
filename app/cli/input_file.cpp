// See input_file.h.
#include "app/cli/input_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <random>
#include <utility>
#include <vector>

#include "core/vision/gray8.h"

namespace aumer::app {
namespace {

// strerror's text, lower-cased like aumer's other messages: "no such file or directory".
std::string problem(int error) {
  std::string text = std::strerror(error);
  if (!text.empty() && text[0] >= 'A' && text[0] <= 'Z') text[0] = static_cast<char>(text[0] - 'A' + 'a');
  return text;
}

std::string size_text(std::size_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%zu MiB", bytes >> 20);
  return text;
}

// While alive, the process' stderr goes to /dev/null: libpng and libjpeg print their warnings ("known
// incorrect sRGB profile", "Premature end of JPEG file") straight to stderr, and OpenCV offers no hook for
// them. The decoder's verdict (an empty image) is what aumer reports. Only for the single-threaded commands.
class SilencedStderr {
 public:
  SilencedStderr() {
    std::fflush(stderr);
    saved_ = ::dup(STDERR_FILENO);
    const int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (saved_ >= 0 && null >= 0) ::dup2(null, STDERR_FILENO);
    if (null >= 0) ::close(null);
  }
  ~SilencedStderr() {
    std::fflush(stderr);
    if (saved_ < 0) return;
    ::dup2(saved_, STDERR_FILENO);
    ::close(saved_);
  }
  SilencedStderr(const SilencedStderr&) = delete;
  SilencedStderr& operator=(const SilencedStderr&) = delete;

 private:
  int saved_ = -1;
};

// A JPEG's main image is complete when its marker sequence, walked from SOI (segments skipped by their
// lengths, so an EXIF thumbnail's own EOI does not count; entropy-coded data scanned for the next marker),
// reaches EOI. libjpeg decodes a truncated file as far as it goes and fills the rest with grey, a picture
// that looks whole to everything after it ("vp" found confident vanishing points in one); bytes after EOI (a
// phone's trailer) are allowed.
bool jpeg_complete(const std::string& bytes) {
  const auto byte = [&](std::size_t i) { return static_cast<unsigned char>(bytes[i]); };
  std::size_t i = 2;  // after SOI
  bool in_scan = false;
  while (i + 1 < bytes.size()) {
    if (byte(i) != 0xFF) {
      if (!in_scan) return false;  // garbage where a marker belongs
      ++i;
      continue;
    }
    const unsigned char marker = byte(i + 1);
    if (in_scan && (marker == 0x00 || (marker >= 0xD0 && marker <= 0xD7) || marker == 0xFF)) {
      i += marker == 0xFF ? 1 : 2;  // stuffed byte, restart marker, or fill
      continue;
    }
    if (marker == 0xD9) return true;  // EOI
    if (marker == 0xFF) {
      ++i;  // fill before a marker
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) {  // stand-alone markers
      i += 2;
      continue;
    }
    if (i + 3 >= bytes.size()) return false;
    const std::size_t length = (std::size_t(byte(i + 2)) << 8) | byte(i + 3);
    if (length < 2) return false;
    i += 2 + length;
    in_scan = marker == 0xDA;  // SOS: entropy-coded data follows its header
  }
  return false;
}

}  // namespace

int open_input_file(const std::string& path, std::uint64_t& size, std::string& error) {
  if (path.empty()) {
    error = "(empty path): no file named";
    return -1;
  }
  // O_NONBLOCK: opening a FIFO with no writer must not wait; the type is checked on the open descriptor.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    error = path + ": " + problem(errno);
    return -1;
  }
  struct stat info {};
  if (::fstat(fd, &info) != 0)
    error = path + ": " + problem(errno);
  else if (S_ISDIR(info.st_mode))
    error = path + ": is a directory, not a file";
  else if (!S_ISREG(info.st_mode))
    error = path + ": is not a regular file (a FIFO, device or socket)";
  else {
    size = static_cast<std::uint64_t>(info.st_size);
    return fd;
  }
  ::close(fd);
  return -1;
}

bool read_input_file(const std::string& path, std::size_t max_bytes, std::string& bytes, std::string& error) {
  bytes.clear();
  std::uint64_t size = 0;
  const int fd = open_input_file(path, size, error);
  if (fd < 0) return false;
  bool ok = true;
  if (size > max_bytes) {
    error = path + ": is larger than the limit of " + size_text(max_bytes);
    ok = false;
  }
  if (ok) {
    // Read to the end, but never past the limit (the file may grow while it is read).
    bytes.resize(static_cast<std::size_t>(size));
    std::size_t used = 0;
    char chunk[65536];
    for (;;) {
      const ssize_t n = ::read(fd, chunk, sizeof chunk);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        error = path + ": cannot read: " + problem(errno);
        ok = false;
        break;
      }
      if (n == 0) break;
      if (used + static_cast<std::size_t>(n) > max_bytes) {
        error = path + ": is larger than the limit of " + size_text(max_bytes);
        ok = false;
        break;
      }
      if (used + static_cast<std::size_t>(n) > bytes.size()) bytes.resize(used + static_cast<std::size_t>(n));
      std::memcpy(bytes.data() + used, chunk, static_cast<std::size_t>(n));
      used += static_cast<std::size_t>(n);
    }
    bytes.resize(ok ? used : 0);
  }
  ::close(fd);
  return ok;
}

namespace {

// Width and height from a PNG's IHDR or a JPEG's start-of-frame header, without decoding; nullopt for other
// formats or a header that does not say.
std::optional<std::pair<std::uint64_t, std::uint64_t>> header_size(const std::string& bytes) {
  const auto byte = [&](std::size_t i) { return std::uint64_t(static_cast<unsigned char>(bytes[i])); };
  const auto be16 = [&](std::size_t i) { return (byte(i) << 8) | byte(i + 1); };
  const auto be32 = [&](std::size_t i) { return (be16(i) << 16) | be16(i + 2); };
  if (bytes.size() >= 24 && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0 &&
      bytes.compare(12, 4, "IHDR") == 0)
    return std::pair{be32(16), be32(20)};
  if (bytes.size() < 4 || byte(0) != 0xFF || byte(1) != 0xD8) return std::nullopt;
  std::size_t i = 2;  // the markers before the first scan, each with its length
  while (i + 3 < bytes.size() && byte(i) == 0xFF) {
    const std::uint64_t marker = byte(i + 1);
    if (marker == 0xFF) {
      ++i;  // fill
      continue;
    }
    if (marker == 0xDA || marker == 0xD9) break;  // a scan, or the end, before any frame header
    const bool start_of_frame = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 &&
                                marker != 0xCC;  // SOF0–SOF15, not DHT, JPG, DAC
    if (start_of_frame && i + 8 < bytes.size()) return std::pair{be16(i + 7), be16(i + 5)};  // width, height
    i += 2 + be16(i + 2);
  }
  return std::nullopt;
}

}  // namespace

cv::Mat read_gray_image(const std::string& path, std::string& error) {
  std::string bytes;
  if (!read_input_file(path, kMaxDataFileBytes, bytes, error)) return {};
  if (const auto size = header_size(bytes); size && size->first * size->second > kMaxImagePixels) {
    char text[160];
    std::snprintf(text, sizeof text, ": the image is %llu x %llu pixels, more than the %llu million read",
                  static_cast<unsigned long long>(size->first), static_cast<unsigned long long>(size->second),
                  static_cast<unsigned long long>(kMaxImagePixels / 1'000'000));
    error = path + text;
    return {};
  }
  cv::Mat image;
  if (!bytes.empty()) {
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8U, bytes.data());
    SilencedStderr quiet;
    try {
      // Any depth, so that a 16-bit file keeps its low bits for to_gray8 (which says why).
      image = vision::to_gray8(cv::imdecode(buffer, cv::IMREAD_GRAYSCALE | cv::IMREAD_ANYDEPTH));
    } catch (const cv::Exception&) {
      image.release();
    }
  }
  if (image.empty()) {
    error = path + ": cannot decode the image (truncated, corrupt or not an image)";
  } else if (bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xFF &&
             static_cast<unsigned char>(bytes[1]) == 0xD8 && !jpeg_complete(bytes)) {
    error = path + ": the JPEG is truncated (its image data ends before the end-of-image marker)";
    image.release();
  }
  return image;
}

namespace {

// A temporary file beside PATH (PATH.tmp.XXXXXX, a name no one else's: a fixed PATH.tmp replaced a user's
// file of that name, and two outputs given the same path shared one), written, flushed, synced and closed,
// ready to be renamed over PATH (a regular file or nothing). Created 0666 under the umask, as a plain open
// makes a file; replacing a file, it takes that file's mode and, where it may, its owner (rename gives PATH
// the temporary's inode). `temporary` is its name.
bool write_temporary(const std::string& path, const std::string& text, std::string& temporary,
                     std::string& error) {
  // Only a regular file (or nothing yet) is replaced: renaming over /dev/full or a FIFO would swap a device
  // node for a file.
  struct stat info {};
  const bool exists = lstat(path.c_str(), &info) == 0;
  if (exists && !S_ISREG(info.st_mode)) {
    error = path + ": is not a regular file";
    return false;
  }
  // O_EXCL under a random name, not mkstemp (0600) and a umask read by setting it: that sets the process's
  // umask to 0 for a moment (review).
  static const char kLetters[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
  std::random_device entropy;
  int fd = -1;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    std::string name = path + ".tmp.";
    for (int k = 0; k < 6; ++k)
      name += kLetters[entropy() % (sizeof kLetters - 1)];
    fd = ::open(name.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) temporary = name;
    if (fd < 0 && errno != EEXIST) break;
  }
  if (fd < 0) {
    error = path + ": " + problem(errno);
    return false;
  }
  if (exists) {
    if (fchown(fd, info.st_uid, info.st_gid) != 0) {
      // Not ours to give away (an unprivileged writer): the file becomes the writer's, as a copy would.
    }
    if (fchmod(fd, info.st_mode & 07777) != 0) {
      const int saved = errno;
      close(fd);
      std::remove(temporary.c_str());
      error = path + ": " + problem(saved);
      return false;
    }
  }
  FILE* file = fdopen(fd, "wb");
  if (!file) {
    const int saved = errno;
    close(fd);
    std::remove(temporary.c_str());
    error = path + ": " + problem(saved);
    return false;
  }
  const bool written = std::fwrite(text.data(), 1, text.size(), file) == text.size();
  int saved = errno;
  const bool flushed = std::fflush(file) == 0 && fsync(fileno(file)) == 0;
  if (written && !flushed) saved = errno;
  const bool closed = std::fclose(file) == 0;
  if (written && flushed && !closed) saved = errno;
  if (!written || !flushed || !closed) {
    std::remove(temporary.c_str());
    error = path + ": " + problem(saved);
    return false;
  }
  return true;
}

// The file a path names, whether or not it exists yet: two outputs naming one file (`x.yaml`, `./x.yaml`)
// would write one over the other.
std::filesystem::path same_file_key(const std::string& path) {
  std::error_code ec;
  const std::filesystem::path key = std::filesystem::weakly_canonical(path, ec);
  return ec ? std::filesystem::absolute(path, ec) : key;
}

}  // namespace

bool write_text_files(const std::vector<FileToWrite>& files, std::string& error) {
  for (std::size_t i = 0; i < files.size(); ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (same_file_key(files[i].path) == same_file_key(files[k].path)) {
        error = files[i].path + ": the same file as " + files[k].path + " (each output needs its own)";
        return false;
      }
  std::vector<std::string> temporaries;
  for (const FileToWrite& file : files) {
    std::string temporary;
    if (!write_temporary(file.path, file.text, temporary, error)) {
      for (const std::string& written : temporaries)
        std::remove(written.c_str());
      return false;
    }
    temporaries.push_back(temporary);
  }
  for (std::size_t i = 0; i < files.size(); ++i)
    if (std::rename(temporaries[i].c_str(), files[i].path.c_str()) != 0) {
      error = files[i].path + ": " + problem(errno);
      for (std::size_t k = i; k < files.size(); ++k)
        std::remove(temporaries[k].c_str());
      return false;
    }
  return true;
}

bool write_text_file(const std::string& path, const std::string& text, std::string& error) {
  return write_text_files({{path, text}}, error);
}

bool write_image_file(const std::string& path, const cv::Mat& image, std::string& error) {
  const std::string type = std::filesystem::path(path).extension().string();
  if (type.empty()) {
    error = path + ": no image type (.png, .jpg) in its name";
    return false;
  }
  std::vector<unsigned char> encoded;
  bool ok = false;
  {
    SilencedStderr quiet;
    try {
      ok = cv::imencode(type, image, encoded);
    } catch (const cv::Exception&) {
      ok = false;
    }
  }
  if (!ok) {
    error = path + ": cannot be encoded as " + type;
    return false;
  }
  return write_text_file(path, std::string(encoded.begin(), encoded.end()), error);
}

std::string prepare_output_folder(const std::string& dir) {
  std::error_code ec;
  if (std::filesystem::exists(dir, ec) && !std::filesystem::is_directory(dir, ec))
    return "exists and is not a folder";
  std::filesystem::create_directories(dir, ec);
  if (ec) return ec.message();
  if (!std::filesystem::is_directory(dir, ec)) return "is not a folder";
  if (::access(dir.c_str(), W_OK) != 0) return std::strerror(errno);
  return {};
}

}  // namespace aumer::app
