// The session log (`--log DIR`, CONVENTIONS.md): DIR/session.csv, one row per control step with the thesis'
// data (timestamps, wheel speeds, encoder counts, pose metrics) for PlotJuggler, and DIR/session.mcap with
// the same as JSON messages for Foxglove. Both are flushed at least once a second: a crash loses at most the
// last.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include "app/engine.h"
#include "app/mcap_writer.h"

namespace aumer::app {

class SessionLog {
 public:
  ~SessionLog();
  bool open(const std::string& dir, std::string& error);
  void write(const EngineSnapshot& s);
  void close();

 private:
  std::FILE* csv_ = nullptr;
  McapWriter mcap_;
  std::uint16_t state_channel_ = 0, vision_channel_ = 0;
  std::uint64_t first_us_ = 0, last_flush_us_ = 0, last_frame_logged_ = ~0ull;
  std::int64_t epoch_offset_ns_ = 0;
};

}  // namespace aumer::app
