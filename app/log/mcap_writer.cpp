// See mcap_writer.h. Record layout (spec "Records"): opcode (1 byte), content length (uint64 LE), content.
// Strings are a uint32 length and bytes; maps and arrays a uint32 byte length and entries.
#include "app/log/mcap_writer.h"

#include <algorithm>
#include <array>
#include <tuple>

#include "app/version/version.h"

namespace aumer::app {
namespace {

constexpr char kMagic[] = "\x89MCAP0\r\n";
enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F
};

void put_u16(std::string& out, std::uint16_t v) {
  for (int i = 0; i < 2; ++i)
    out.push_back(static_cast<char>(v >> (8 * i)));
}
void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i)
    out.push_back(static_cast<char>(v >> (8 * i)));
}
void put_u64(std::string& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i)
    out.push_back(static_cast<char>(v >> (8 * i)));
}
void put_string(std::string& out, const std::string& s) {
  put_u32(out, static_cast<std::uint32_t>(s.size()));
  out += s;
}
std::string record(std::uint8_t opcode, const std::string& body) {
  std::string out(1, static_cast<char>(opcode));
  put_u64(out, body.size());
  return out + body;
}
std::string schema_record(std::uint16_t id, const std::string& name, const std::string& data) {
  std::string schema;
  put_u16(schema, id);
  put_string(schema, name);
  put_string(schema, "jsonschema");
  put_string(schema, data);  // bytes: uint32 length prefix, like a string
  return record(kSchema, schema);
}
std::string channel_record(std::uint16_t id, std::uint16_t schema_id, const std::string& topic) {
  std::string channel;
  put_u16(channel, id);
  put_u16(channel, schema_id);
  put_string(channel, topic);
  put_string(channel, "json");
  put_u32(channel, 0);  // empty metadata map
  return record(kChannel, channel);
}

}  // namespace

std::uint32_t crc32(const void* data, std::size_t length, std::uint32_t crc) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k)
        c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  crc = ~crc;
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < length; ++i)
    crc = table[(crc ^ bytes[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

McapWriter::~McapWriter() {
  close();
}

bool McapWriter::open(const std::string& path, std::string& error) {
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) {
    error = path + ": cannot create the MCAP file";
    return false;
  }
  put(std::string(kMagic, 8));
  std::string header;
  put_string(header, "");                                 // profile: none (JSON messages)
  put_string(header, std::string("aumer ") + version());  // library: which build wrote the log
  put(record(kHeader, header));
  return true;
}

void McapWriter::put(const std::string& bytes) {
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) write_failed_ = true;
  data_crc_ = crc32(bytes.data(), bytes.size(), data_crc_);
  offset_ += bytes.size();
}

std::uint16_t McapWriter::add_channel(const std::string& topic, const std::string& schema_name,
                                      const std::string& json_schema) {
  auto schema = std::find_if(schemas_.begin(), schemas_.end(),
                             [&](const Schema& s) { return s.name == schema_name && s.data == json_schema; });
  if (schema == schemas_.end()) {
    // Schema ids start at 1: 0 means "no schema" (spec, Channel).
    schemas_.push_back({static_cast<std::uint16_t>(schemas_.size() + 1), schema_name, json_schema});
    schema = schemas_.end() - 1;
    if (file_) put(schema_record(schema->id, schema->name, schema->data));
  }
  const auto id = static_cast<std::uint16_t>(channels_.size());
  channels_.push_back({id, schema->id, topic});
  if (file_) {
    put(channel_record(id, schema->id, topic));
    if (std::fflush(file_) != 0) write_failed_ = true;
  }
  sequence_.push_back(0);
  channel_messages_.push_back(0);
  return id;
}

void McapWriter::write(std::uint16_t channel, std::uint64_t log_time_ns, const std::string& json) {
  if (!file_ || channel >= sequence_.size()) return;
  std::string message;
  put_u16(message, channel);
  put_u32(message, sequence_[channel]++);
  put_u64(message, log_time_ns);
  put_u64(message, log_time_ns);
  message += json;
  if (chunk_records_.empty()) chunk_start_ns_ = chunk_end_ns_ = log_time_ns;
  chunk_start_ns_ = std::min(chunk_start_ns_, log_time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, log_time_ns);
  chunk_index_[channel].emplace_back(log_time_ns, chunk_records_.size());
  chunk_records_ += record(kMessage, message);
  if (!messages_) first_ns_ = last_ns_ = log_time_ns;
  first_ns_ = std::min(first_ns_, log_time_ns);
  last_ns_ = std::max(last_ns_, log_time_ns);
  ++messages_;
  ++channel_messages_[channel];
}

void McapWriter::flush_chunk() {
  if (!file_ || chunk_records_.empty()) return;
  std::string chunk;
  put_u64(chunk, chunk_start_ns_);
  put_u64(chunk, chunk_end_ns_);
  put_u64(chunk, chunk_records_.size());
  put_u32(chunk, crc32(chunk_records_.data(), chunk_records_.size()));
  put_string(chunk, "");  // no compression
  put_u64(chunk, chunk_records_.size());
  chunk += chunk_records_;
  ChunkIndex index{chunk_start_ns_, chunk_end_ns_, offset_, 0, 0, {}, chunk_records_.size()};
  // Chunk, then its message indexes, in one write: a crash leaves either the whole group or a torn tail.
  std::string bytes = record(kChunk, chunk);
  index.length = bytes.size();
  for (auto& [channel, entries] : chunk_index_) {
    // Ordered by log time (spec, Message Index); messages arrive in order, so this is a stable no-op then.
    std::stable_sort(entries.begin(), entries.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::string body;
    put_u16(body, channel);
    put_u32(body, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [time_ns, at] : entries) {
      put_u64(body, time_ns);
      put_u64(body, at);
    }
    index.index_offsets[channel] = offset_ + bytes.size();
    bytes += record(kMessageIndex, body);
  }
  index.index_length = bytes.size() - index.length;
  put(bytes);
  if (std::fflush(file_) != 0) write_failed_ = true;
  chunk_indexes_.push_back(std::move(index));
  chunk_records_.clear();
  chunk_index_.clear();
}

void McapWriter::close() {
  if (!file_) return;
  flush_chunk();
  std::string data_end;
  put_u32(data_end, data_crc_);  // CRC of everything before this record (spec, Data End)
  put(record(kDataEnd, data_end));

  // The summary section: groups of records of one opcode, each located by a summary offset.
  const std::uint64_t summary_start = offset_;
  std::string summary;
  std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>> groups;
  auto group = [&](std::uint8_t opcode, const std::string& bytes) {
    if (bytes.empty()) return;
    groups.emplace_back(opcode, summary_start + summary.size(), bytes.size());
    summary += bytes;
  };
  std::string group_bytes;
  for (const Schema& s : schemas_)
    group_bytes += schema_record(s.id, s.name, s.data);
  group(kSchema, group_bytes);
  group_bytes.clear();
  for (const Channel& c : channels_)
    group_bytes += channel_record(c.id, c.schema_id, c.topic);
  group(kChannel, group_bytes);
  std::string stats;
  put_u64(stats, messages_);
  put_u16(stats, static_cast<std::uint16_t>(schemas_.size()));
  put_u32(stats, static_cast<std::uint32_t>(channels_.size()));
  put_u32(stats, 0);  // attachments
  put_u32(stats, 0);  // metadata
  put_u32(stats, static_cast<std::uint32_t>(chunk_indexes_.size()));
  put_u64(stats, first_ns_);
  put_u64(stats, last_ns_);
  std::string counts;
  for (const Channel& c : channels_) {
    put_u16(counts, c.id);
    put_u64(counts, channel_messages_[c.id]);
  }
  put_string(stats, counts);  // map<uint16, uint64>: uint32 byte length, entries
  group(kStatistics, record(kStatistics, stats));
  group_bytes.clear();
  for (const ChunkIndex& c : chunk_indexes_) {
    std::string body;
    put_u64(body, c.start_ns);
    put_u64(body, c.end_ns);
    put_u64(body, c.offset);
    put_u64(body, c.length);
    std::string offsets;
    for (const auto& [channel, at] : c.index_offsets) {
      put_u16(offsets, channel);
      put_u64(offsets, at);
    }
    put_string(body, offsets);
    put_u64(body, c.index_length);
    put_string(body, "");   // compression
    put_u64(body, c.size);  // compressed size (= uncompressed: no compression)
    put_u64(body, c.size);
    group_bytes += record(kChunkIndex, body);
  }
  group(kChunkIndex, group_bytes);
  const std::uint64_t summary_offset_start = summary_start + summary.size();
  for (const auto& [opcode, start, length] : groups) {
    std::string body(1, static_cast<char>(opcode));
    put_u64(body, start);
    put_u64(body, length);
    summary += record(kSummaryOffset, body);
  }
  // The footer's CRC covers the summary section, the summary offsets and the footer up to the CRC itself.
  std::string footer(1, static_cast<char>(kFooter));
  put_u64(footer, 8 + 8 + 4);
  put_u64(footer, summary_start);
  put_u64(footer, summary_offset_start);
  const std::uint32_t summary_crc =
      crc32(footer.data(), footer.size(), crc32(summary.data(), summary.size()));
  put_u32(footer, summary_crc);
  put(summary);
  put(footer);
  put(std::string(kMagic, 8));
  if (std::fclose(file_) != 0) write_failed_ = true;
  file_ = nullptr;
}

}  // namespace aumer::app
