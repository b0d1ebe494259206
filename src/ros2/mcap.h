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

struct McapLimits {
  uint64_t max_chunk_bytes = uint64_t{1} << 31;  // one decompressed chunk
};

// Parses an MCAP file held in memory (data must outlive the result).
// Throws InputError naming source: not an MCAP file, a record that runs past
// the end (truncated), a chunk that does not decompress to its declared size
// or CRC, an unknown compression, a schema or channel defined twice
// differently, a message on a channel that the file does not define.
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
