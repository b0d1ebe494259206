// MCAP (https://mcap.dev/spec), the storage of rosbag2 since ROS 2 Iron:
// the records a touchcal recording needs, read from memory, and a writer
// for the tests. No MCAP library: Debian 12 has none.
//
// Reading: the magic, then every record in file order (opcode uint8,
// length uint64, content); Schema, Channel and Message records, also inside
// Chunk records (compression "", "zstd" or "lz4" frames, the uncompressed
// CRC checked when it is not 0); every other record (Header, Footer's
// summary, indexes, statistics, attachments, metadata, unknown opcodes) is
// skipped by its length. A file must end with a Footer and the magic.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace touchcal {
namespace ros2 {

struct McapSchema {
  uint16_t id = 0;
  std::string name;      // the ROS 2 type, e.g. geometry_msgs/msg/PoseStamped
  std::string encoding;  // ros2msg, ros2idl, ...
};

struct McapChannel {
  uint16_t id = 0;
  uint16_t schema_id = 0;  // 0: no schema
  std::string topic;
  std::string message_encoding;  // cdr for ROS 2
};

struct McapMessage {
  uint16_t channel_id = 0;
  int64_t log_time = 0;  // ns
  const uint8_t* data = nullptr;
  size_t size = 0;
};

struct McapContents {
  std::map<uint16_t, McapSchema> schemas;
  std::map<uint16_t, McapChannel> channels;
  std::vector<McapMessage> messages;  // in file order
  // The decompressed chunks the messages point into (or into the file).
  std::deque<std::vector<uint8_t>> chunks;
  // The type of a channel: its schema's name, "" without one.
  std::string TypeOf(const McapChannel& c) const;
};

// The decompressed bytes one file may hold (docs/robustness.md, "Limits"):
// a chunk's declared uncompressed size is checked against them before it is
// decompressed, so that a small file cannot claim gigabytes.
constexpr uint64_t kMaxMcapChunkBytes = uint64_t{256} << 20;  // 256 MiB
constexpr uint64_t kMaxMcapFileBytes = uint64_t{4} << 30;     // 4 GiB

struct McapLimits {
  uint64_t max_chunk_bytes = kMaxMcapChunkBytes;  // one decompressed chunk
  uint64_t max_file_bytes = kMaxMcapFileBytes;    // all chunks of a file
};

// Where a message's bytes are: in the file (chunk == kInFile, offset from
// the start of the file) or in a chunk (its index in McapIndex::chunks,
// offset into its decompressed records).
struct McapMessageRef {
  static constexpr size_t kInFile = static_cast<size_t>(-1);
  uint16_t channel_id = 0;
  int64_t log_time = 0;  // ns
  size_t chunk = kInFile;
  size_t offset = 0, size = 0;
};

// A Chunk record: its compressed records in the file and what they
// decompress to.
struct McapChunkRef {
  size_t at = 0;              // the record's offset in the file
  size_t records = 0, n = 0;  // the compressed records: offset, length
  uint64_t size = 0;          // uncompressed
  uint32_t crc = 0;
  std::string compression;
};

// The schemas and channels of a file, and where the messages of the
// channels asked for are; decompresses each chunk once and keeps none.
struct McapIndex {
  std::map<uint16_t, McapSchema> schemas;
  std::map<uint16_t, McapChannel> channels;
  std::vector<McapMessageRef> messages;  // in file order
  std::vector<McapChunkRef> chunks;
  std::string TypeOf(const McapChannel& c) const;
};

// Parses an MCAP file held in memory. Throws InputError naming source: not
// an MCAP file, a record that runs past the end (truncated), a chunk that
// declares more than the limits or does not decompress to its declared
// size or CRC, an unknown compression, a schema or channel defined twice
// differently, a message on a channel that the file does not define.
// keep(channel_id): index the messages of that channel (none when empty).
McapIndex IndexMcap(const uint8_t* data, size_t size, const std::string& source,
                    const McapLimits& limits = {},
                    const std::function<bool(uint16_t)>& keep = {});
// The decompressed records of chunk i of index (checked as IndexMcap did).
std::vector<uint8_t> DecompressChunk(const uint8_t* data,
                                     const McapIndex& index, size_t i,
                                     const std::string& source);

// The whole file at once (IndexMcap of every channel, then every chunk
// decompressed and kept; data must outlive the result), for the tests and
// the fuzzer.
McapContents ReadMcap(const uint8_t* data, size_t size,
                      const std::string& source, const McapLimits& limits = {});

// CRC-32 (ISO-HDLC, as zlib), the CRC of MCAP.
uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc = 0);

// Writes an MCAP file in memory: Header (profile ros2), one Schema and
// Channel per topic, the messages in chunks of about chunk_bytes compressed
// with compression ("", "zstd" or "lz4"), DataEnd, a summary (schemas,
// channels, chunk indexes) and the Footer.
class McapWriter {
 public:
  explicit McapWriter(std::string compression = "",
                      size_t chunk_bytes = 1 << 20, bool chunk_crc = true);
  // The channel of topic (created with its schema on first use).
  uint16_t Channel(const std::string& topic, const std::string& type);
  void Write(uint16_t channel, int64_t log_time,
             const std::vector<uint8_t>& data);
  std::vector<uint8_t> Finish();

 private:
  void FlushChunk();
  std::string compression_;
  size_t chunk_bytes_;
  bool chunk_crc_;
  std::vector<uint8_t> out_, chunk_, summary_;
  std::map<std::string, uint16_t> channels_;
  std::map<std::string, uint16_t> schemas_;
  std::vector<std::vector<uint8_t>> definitions_;  // schema + channel records
  std::vector<std::vector<uint8_t>> chunk_indexes_;
  int64_t chunk_start_ = 0, chunk_end_ = 0;
  uint32_t sequence_ = 0;
};

}  // namespace ros2
}  // namespace touchcal
