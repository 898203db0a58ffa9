// Helpers shared by the tests: the host firmware as a child process, the monotonic clock, and an independent
// MCAP reader (records, chunk CRCs; stops where a file was cut short, as a streaming reader does).
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "app/log/mcap_writer.h"

namespace aumer::test {

inline std::uint64_t now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// A firmware link's path of this test's own in the temporary directory (the process id keeps parallel runs
// apart), removed at the end with its lock file: aumer-firmware leaves LINK.lock by design (removing it would
// race the next instance), and the test knows no instance follows; without this every run left one in /tmp.
struct TempLink {
  explicit TempLink(const std::string& stem)
      : path((std::filesystem::temp_directory_path() / (stem + "-" + std::to_string(::getpid()))).string()) {}
  ~TempLink() {
    std::error_code ignored;
    std::filesystem::remove(path, ignored);
    std::filesystem::remove(path + ".lock", ignored);
  }
  TempLink(const TempLink&) = delete;
  TempLink& operator=(const TempLink&) = delete;
  const std::string path;
};

// `aumer-firmware --pty LINK` as a child process, terminated with SIGTERM on destruction.
class FirmwareProcess {
 public:
  explicit FirmwareProcess(const std::string& link, const std::string& baud = "") : link_(link) {
    pid_ = fork();
    if (pid_ == 0) {
      if (baud.empty())
        execl(AUMER_FIRMWARE_BINARY, AUMER_FIRMWARE_BINARY, "--pty", link.c_str(),
              static_cast<char*>(nullptr));
      else
        execl(AUMER_FIRMWARE_BINARY, AUMER_FIRMWARE_BINARY, "--pty", link.c_str(), "--baud", baud.c_str(),
              static_cast<char*>(nullptr));
      _exit(127);
    }
    for (int i = 0; i < 200 && !std::filesystem::is_symlink(link); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  int terminate() {
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  ~FirmwareProcess() {
    if (pid_ > 0) terminate();
  }

 private:
  std::string link_;
  pid_t pid_ = -1;
};

template <class T>
T get(const std::string& data, std::size_t at) {
  T value = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i)
    value |= T(static_cast<unsigned char>(data[at + i])) << (8 * i);
  return value;
}

struct McapSummary {
  bool magic_ok = false, footer_ok = false;
  int schemas = 0, channels = 0, chunks = 0, messages = 0, bad_chunk_crcs = 0;
  std::vector<std::string> payloads;
};

// Reads records until the data ends or a record is cut short (what a streaming reader does).
inline McapSummary read_mcap(const std::string& data) {
  McapSummary out;
  out.magic_ok = data.size() >= 8 && data.compare(0, 8, std::string("\x89MCAP0\r\n", 8)) == 0;
  std::size_t at = 8;
  bool summary = false;  // past the data-end record: the summary repeats the schemas and channels
  auto scan = [&](const std::string& bytes, std::size_t pos, std::size_t end, auto& self) -> void {
    while (pos + 9 <= end) {
      const auto opcode = static_cast<unsigned char>(bytes[pos]);
      const auto length = get<std::uint64_t>(bytes, pos + 1);
      if (pos + 9 + length > end) return;  // truncated
      const std::size_t body = pos + 9;
      if (opcode == 0x03 && !summary) ++out.schemas;
      if (opcode == 0x04 && !summary) ++out.channels;
      if (opcode == 0x0F) summary = true;
      if (opcode == 0x05) {
        ++out.messages;
        out.payloads.push_back(bytes.substr(body + 22, length - 22));
      }
      if (opcode == 0x06) {
        ++out.chunks;
        const auto crc = get<std::uint32_t>(bytes, body + 24);
        const auto compression_length = get<std::uint32_t>(bytes, body + 28);
        const std::size_t records_at = body + 32 + compression_length + 8;
        const auto records_length = get<std::uint64_t>(bytes, body + 32 + compression_length);
        if (app::crc32(bytes.data() + records_at, records_length) != crc) ++out.bad_chunk_crcs;
        self(bytes, records_at, records_at + records_length, self);
      }
      if (opcode == 0x02)
        out.footer_ok = end >= 8 && bytes.compare(end - 8, 8, std::string("\x89MCAP0\r\n", 8)) == 0;
      pos = body + length;
    }
  };
  scan(data, at, data.size(), scan);
  return out;
}

}  // namespace aumer::test
