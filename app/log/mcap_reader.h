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
  std::string data;               // empty when scan_mcap_file did not keep it
  std::uint64_t data_offset = 0;  // where the data is in the file, and its size
  std::uint64_t data_size = 0;
};

// The messages on `topics` (all when empty), in file order. False with `error` naming `name` when the bytes
// are not MCAP, a chunk's CRC is wrong, a chunk is compressed, or a record runs past the end of a file that
// has its closing magic (damaged, not cut short). `cut_short_at`, when given, is set to the byte at which a
// file without its end (a crash, a power loss) stops, or 0 for a whole one.
bool read_mcap_messages(const std::string& bytes, const std::string& name,
                        const std::vector<std::string>& topics, std::vector<McapMessage>& messages,
                        std::string& error, std::size_t* cut_short_at = nullptr);

// As read_mcap_messages, but read from the file `path` a record at a time (a log of any size: a chunk of
// more than 256 MiB is refused), keeping the data of the messages on `keep_data` topics only; the others
// have their data's place in the file (read_mcap_data). `error` names the path as read_input_file does.
bool scan_mcap_file(const std::string& path, const std::vector<std::string>& topics,
                    const std::vector<std::string>& keep_data, std::vector<McapMessage>& messages,
                    std::string& error, std::size_t* cut_short_at = nullptr);

// The data of `message` from the open file `fd`; false when it cannot be read whole.
bool read_mcap_data(int fd, const McapMessage& message, std::string& data);

}  // namespace aumer::app
