// Reads the messages of an MCAP file (https://mcap.dev/spec) as McapWriter writes it: uncompressed chunks,
// each checked against its CRC. Reads records in order, as a streaming reader does, so a file cut short by a
// crash gives its messages up to the last complete chunk.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace aumer::app {

struct McapMessage {
  std::string topic;
  std::uint64_t log_time_ns = 0;
  std::string data;
};

// The messages on `topics` (all when empty), in file order. False with `error` naming `name` when the bytes
// are not MCAP, a chunk's CRC is wrong, a chunk is compressed, or a record runs past the end of a file that
// has its closing magic (damaged, not cut short). `cut_short_at`, when given, is set to the byte at which a
// file without its end (a crash, a power loss) stops, or 0 for a whole one.
bool read_mcap_messages(const std::string& bytes, const std::string& name,
                        const std::vector<std::string>& topics, std::vector<McapMessage>& messages,
                        std::string& error, std::size_t* cut_short_at = nullptr);

}  // namespace aumer::app
