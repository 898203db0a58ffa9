// Every file aumer reads as input (configuration, console script, images, calibration images, a sim run's
// CSV) is read through here: it must be a regular file of bounded size. A FIFO, a device, a directory, a
// symlink loop or a path that cannot be looked up gives one error naming the file and the problem; nothing
// blocks, reads without bound or throws.
#pragma once

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace aumer::app {

// Limits on what is read as a whole file.
inline constexpr std::size_t kMaxTextFileBytes = 4u << 20;    // configuration, script: 4 MiB
inline constexpr std::size_t kMaxDataFileBytes = 256u << 20;  // an image or a sim run's CSV: 256 MiB
// An image's pixels: 100 million, twice a 48-megapixel phone photograph's. A PNG or JPEG whose header says
// more is refused before it is decoded (a 431 KB PNG of 20 000 × 20 000 took 2 s and 471 MB to decode).
inline constexpr std::uint64_t kMaxImagePixels = 100'000'000;

// Opens `path` for reading as read_input_file checks it (a regular file, nothing that blocks), for a file
// read in parts: the descriptor and the size, or −1 with `error` = "PATH: problem".
int open_input_file(const std::string& path, std::uint64_t& size, std::string& error);

// Reads all of `path` into `bytes`. False with `error` = "PATH: problem" when the path cannot be looked up
// or opened, is not a regular file, or holds more than `max_bytes`.
bool read_input_file(const std::string& path, std::size_t max_bytes, std::string& bytes, std::string& error);

// An image file as 8-bit gray (colour converted). Empty with `error` = "PATH: problem" when it cannot be
// read (read_input_file) or decoded, or its header gives more than kMaxImagePixels. The decoders' own
// warnings (libpng, libjpeg) do not reach stderr.
cv::Mat read_gray_image(const std::string& path, std::string& error);

// Makes `dir` (and its parents) a folder to write into: empty when it is one, else why not ("exists and is
// not a folder", "Permission denied", "Read-only file system"), for "cannot write to 'DIR': why" (tryout: the
// message said only "cannot write to").
std::string prepare_output_folder(const std::string& dir);

// Writes `text` (any bytes) as `path`, whole or not at all: into PATH.tmp beside it, flushed, synced and
// closed, then renamed over PATH, which must be a regular file if it exists (a symlink, device or FIFO is
// refused). False with `error` = "PATH: problem" (a full disk, an unwritable directory) and PATH untouched:
// a half-written or empty camera.yaml would read as a valid config of built-in defaults.
bool write_text_file(const std::string& path, const std::string& text, std::string& error);

// Files that belong together (calibrate's camera.yaml and camera_info), as write_text_file writes one, but
// all whole before any is replaced: every PATH.tmp is written and synced first, then they are renamed. On a
// full disk no target is touched (before, the first was replaced when the second did not fit).
struct FileToWrite {
  std::string path, text;
};
bool write_text_files(const std::vector<FileToWrite>& files, std::string& error);

// An image encoded in memory by the encoder its extension names (.png, .jpg), then written as
// write_text_file writes. cv::imwrite does not check its last write or its close, so on a full disk a PNG
// cut short by up to 4 KiB came back as written; and the encoders' own messages ("libpng error: Write
// Error") came before aumer's line. False with `error` = "PATH: problem".
bool write_image_file(const std::string& path, const cv::Mat& image, std::string& error);

}  // namespace aumer::app
