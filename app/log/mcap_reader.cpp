// See mcap_reader.h. Record layout: opcode (1 byte), content length (uint64 LE), content.
#include "app/log/mcap_reader.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <map>

#include "app/cli/input_file.h"
#include "app/log/mcap_writer.h"

namespace aumer::app {
namespace {

template <typename T>
T get(const std::string& bytes, std::size_t at) {
  T value = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i)
    value |= static_cast<T>(static_cast<unsigned char>(bytes[at + i])) << (8 * i);
  return value;
}

struct Scan {
  const std::vector<std::string>& topics;
  std::vector<McapMessage>& messages;
  const std::vector<std::string>* keep_data = nullptr;  // null: keep every message's data
  std::uint64_t base = 0;                               // the file offset of the buffer's first byte
  std::map<std::uint16_t, std::string> channels;
  std::string error;
  std::size_t cut_at = 0;  // without a data end: the file offset where the records stopped
  bool ended = false;      // the data end record was read

  // What a records() call reads: the file's records after its magic, one record the file reader read, or a
  // chunk's records.
  enum class Part { kFile, kRecord, kChunk };

  // The records in [pos, end); false on an error (a truncated tail just ends the scan).
  bool records(const std::string& bytes, std::size_t pos, std::size_t end, Part part = Part::kFile) {
    while (pos + 9 <= end) {
      const auto opcode = static_cast<unsigned char>(bytes[pos]);
      const auto length = get<std::uint64_t>(bytes, pos + 1);
      if (length > end - pos - 9) {
        // Inside a chunk it is damage, not a cut: the chunk is whole (review: its rest was dropped silently).
        if (part == Part::kChunk) return fail("a record in a chunk runs past the chunk's end");
        cut_at = base + pos;  // cut short here
        return true;
      }
      const std::size_t body = pos + 9;
      if (opcode == 0x04 && length >= 8) {  // Channel: id, schema id, topic
        const auto topic_length = get<std::uint32_t>(bytes, body + 4);
        if (topic_length <= length - 8)
          channels[get<std::uint16_t>(bytes, body)] = bytes.substr(body + 8, topic_length);
      } else if (opcode == 0x05 && length >= 22) {  // Message
        const auto it = channels.find(get<std::uint16_t>(bytes, body));
        if (it != channels.end() &&
            (topics.empty() || std::find(topics.begin(), topics.end(), it->second) != topics.end())) {
          const bool keep =
              !keep_data || std::find(keep_data->begin(), keep_data->end(), it->second) != keep_data->end();
          messages.push_back({it->second, get<std::uint64_t>(bytes, body + 6),
                              keep ? bytes.substr(body + 22, length - 22) : std::string(), base + body + 22,
                              length - 22});
        }
      } else if (opcode == 0x06) {  // Chunk: start, end, size, crc, compression, records
        if (length < 40) return fail("a chunk is malformed");
        const auto crc = get<std::uint32_t>(bytes, body + 24);
        const auto compression_length = get<std::uint32_t>(bytes, body + 28);
        if (compression_length > length - 40) return fail("a chunk is malformed");
        if (compression_length) return fail("its chunks are compressed (only uncompressed chunks are read)");
        const std::size_t at = body + 32 + 8;
        const auto records_length = get<std::uint64_t>(bytes, body + 32);
        if (records_length > length - 40) return fail("a chunk is malformed");
        if (crc && crc32(bytes.data() + at, records_length) != crc)
          return fail("a chunk's CRC does not match");
        if (!records(bytes, at, at + records_length, Part::kChunk)) return false;
      } else if (opcode == 0x0F) {
        ended = true;
        return true;  // data end: the summary repeats what was read
      }
      pos = body + length;
    }
    if (part == Part::kChunk && pos != end) return fail("a chunk's records do not fill it");
    // The file's records ended without a data end: a file cut short, here (after a whole record, as a killed
    // writer leaves it, or within a record's header). Review: a cut after a whole record said byte 8.
    if (part == Part::kFile) cut_at = base + pos;
    return true;
  }
  // After the scan of a file named `name` that ends (`closed`) with the magic or not. Without its data end, a
  // file that still closes with the magic is damaged inside (a length that runs past the end: researcher
  // tryout, a byte changed in a chunk's length replayed 284 of 906 frames as a whole session); one without
  // it was cut short (its writer stopped), its complete part readable.
  bool finish(const std::string& name, bool closed, std::string& out_error, std::size_t* cut_short_at) const {
    if (!ended && closed) {
      out_error = name + ": damaged: the record at byte " + std::to_string(cut_at) +
                  " runs past the end of the file, which has its closing magic (not a file cut short)";
      return false;
    }
    if (cut_short_at) *cut_short_at = ended ? 0 : cut_at;
    return true;
  }
  bool fail(const std::string& why) {
    error = why;
    return false;
  }
};

}  // namespace

bool read_mcap_messages(const std::string& bytes, const std::string& name,
                        const std::vector<std::string>& topics, std::vector<McapMessage>& messages,
                        std::string& error, std::size_t* cut_short_at) {
  if (bytes.size() < 8 || bytes.compare(0, 8, std::string("\x89MCAP0\r\n", 8)) != 0) {
    error = name + ": not an MCAP file";
    return false;
  }
  Scan scan{topics, messages};
  if (!scan.records(bytes, 8, bytes.size())) {
    error = name + ": " + scan.error;
    return false;
  }
  const bool closed =
      bytes.size() >= 16 && bytes.compare(bytes.size() - 8, 8, std::string("\x89MCAP0\r\n", 8)) == 0;
  return scan.finish(name, closed, error, cut_short_at);
}

namespace {

bool read_at(int fd, std::uint64_t offset, std::size_t size, std::string& out) {
  out.resize(size);
  std::size_t used = 0;
  while (used < size) {
    const ssize_t n = ::pread(fd, out.data() + used, size - used, static_cast<off_t>(offset + used));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    used += static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

bool read_mcap_data(int fd, const McapMessage& message, std::string& data) {
  return read_at(fd, message.data_offset, static_cast<std::size_t>(message.data_size), data);
}

bool scan_mcap_file(const std::string& path, const std::vector<std::string>& topics,
                    const std::vector<std::string>& keep_data, std::vector<McapMessage>& messages,
                    std::string& error, std::size_t* cut_short_at) {
  std::uint64_t size = 0;
  const int fd = open_input_file(path, size, error);
  if (fd < 0) return false;
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  std::string head;
  if (size < 8 || !read_at(fd, 0, 8, head) || head != std::string("\x89MCAP0\r\n", 8)) {
    error = path + ": not an MCAP file";
    return false;
  }
  // A record at a time: the ones that matter (channels, messages, chunks) read whole and scanned as
  // read_mcap_messages scans a file in memory; the others skipped.
  constexpr std::uint64_t kMaxRecordBytes = 256ull << 20;
  Scan scan{topics, messages, &keep_data};
  std::uint64_t pos = 8;
  std::string record;
  while (pos + 9 <= size) {
    if (!read_at(fd, pos, 9, record)) break;
    const auto opcode = static_cast<unsigned char>(record[0]);
    const auto length = get<std::uint64_t>(record, 1);
    if (length > size - pos - 9) break;  // cut short at pos (below)
    if (opcode == 0x0F) {
      scan.ended = true;
      break;
    }
    if (opcode == 0x04 || opcode == 0x05 || opcode == 0x06) {
      if (length > kMaxRecordBytes) {
        error = path + ": the record at byte " + std::to_string(pos) + " is larger than 256 MiB";
        return false;
      }
      if (!read_at(fd, pos, static_cast<std::size_t>(9 + length), record)) {
        error = path + ": cannot read the record at byte " + std::to_string(pos);
        return false;
      }
      scan.base = pos;
      if (!scan.records(record, 0, record.size(), Scan::Part::kRecord)) {
        error = path + ": " + scan.error;
        return false;
      }
    }
    pos += 9 + length;
  }
  if (!scan.ended) scan.cut_at = pos;  // where the records stopped (review: after a whole record, byte 8)
  std::string tail;
  const bool closed = size >= 16 && read_at(fd, size - 8, 8, tail) && tail == std::string("\x89MCAP0\r\n", 8);
  return scan.finish(path, closed, error, cut_short_at);
}

}  // namespace aumer::app
