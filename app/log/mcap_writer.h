// An MCAP writer (https://mcap.dev/spec, written from the specification): JSON messages on channels with
// JSON-Schema schemas, grouped into uncompressed chunks, each followed by its message indexes and written and
// flushed whole, so a file cut short by a crash is readable up to its last complete chunk. close() writes the
// data-end record (with the data section's CRC), the summary section (schemas, channels, statistics, chunk
// indexes), the summary offsets and the footer (with the summary's CRC): the file is then indexed, as the
// reference reader (@mcap/core's McapIndexedReader) requires to seek.
#pragma once

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "app/log/channel_writer.h"

namespace aumer::app {

class McapWriter final : public ChannelWriter {
 public:
  ~McapWriter() override;
  bool open(const std::string& path, std::string& error);
  // Registers a channel for `topic` (schemas are shared by name); returns its id. Call before the first
  // message.
  std::uint16_t add_channel(const std::string& topic, const std::string& schema_name,
                            const std::string& json_schema) override;
  void write(std::uint16_t channel, std::uint64_t log_time_ns, const std::string& json) override;
  // Writes the pending messages as one chunk with its message indexes and flushes the file.
  void flush_chunk();
  void close();
  bool is_open() const { return file_ != nullptr; }
  // A short write, flush or close since open (a full disk): the file is not the whole log.
  bool write_failed() const { return write_failed_; }
  std::uint64_t bytes_written() const { return offset_; }

 private:
  struct Schema {
    std::uint16_t id;
    std::string name, data;
  };
  struct Channel {
    std::uint16_t id, schema_id;
    std::string topic;
  };
  struct ChunkIndex {
    std::uint64_t start_ns, end_ns, offset, length, index_length;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
    std::uint64_t size;
  };
  void put(const std::string& bytes);  // to the file, counting the offset and the data section's CRC
  std::FILE* file_ = nullptr;
  bool write_failed_ = false;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<std::uint32_t> sequence_;
  std::vector<std::uint64_t> channel_messages_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::uint64_t messages_ = 0, first_ns_ = 0, last_ns_ = 0;
  // The open chunk: its records, its time span, and per channel (log time, offset in the records).
  std::string chunk_records_;
  std::uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
};

// CRC-32 (IEEE 802.3, reflected), as MCAP uses; `crc` continues a previous value.
std::uint32_t crc32(const void* data, std::size_t length, std::uint32_t crc = 0);

}  // namespace aumer::app
