// The storage files of a rosbag2 bag: SQLite 3 (.db3) and MCAP (.mcap),
// behind one interface for the reader (src/ros2/rosbag2_reader.cc) and the
// test writer. Private to touchcal_rosbag2; no SQLite or zstd header here.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "src/ros2/mcap.h"

namespace touchcal {
namespace ros2 {

struct StorageTopic {
  std::string name;
  std::string type;                  // e.g. sensor_msgs/msg/Image
  std::string serialization_format;  // cdr
};

// One message: its topic, the bag's receive time (ns since the epoch) and
// the serialized bytes (valid during the call only).
using MessageVisitor =
    std::function<void(const StorageTopic& topic, int64_t time_ns,
                       const uint8_t* data, size_t size)>;

// A message's place in its storage file: a .db3 row id (at), or an MCAP
// message (at its McapMessageRef::chunk, then offset, size and channel).
struct MessageRef {
  uint64_t at = 0, offset = 0, size = 0;
  uint16_t channel = 0;
};

class StorageReader {
 public:
  virtual ~StorageReader() = default;
  virtual const std::vector<StorageTopic>& Topics() const = 0;
  // The messages of the named topics in time order (ties: file order).
  virtual void Visit(const std::set<std::string>& topics,
                     const MessageVisitor& visit) = 0;
  // Where the message that visit is called with is (valid during the
  // call), to read it again with Fetch.
  virtual MessageRef Current() const = 0;
  // The message at ref again (visit called once): a .db3 row, or an MCAP
  // message (its chunk decompressed again, checked as Visit checked it).
  virtual void Fetch(const MessageRef& ref, const MessageVisitor& visit) = 0;
};

// Throw InputError naming the file: not a .db3 / MCAP file, truncated.
std::unique_ptr<StorageReader> OpenDb3(const std::filesystem::path& file);
std::unique_ptr<StorageReader> OpenMcap(const std::filesystem::path& file,
                                        const McapLimits& limits = {});

class StorageWriter {
 public:
  virtual ~StorageWriter() = default;
  virtual void Write(const std::string& topic, const std::string& type,
                     int64_t time_ns, const std::vector<uint8_t>& data) = 0;
  virtual void Close() = 0;
};

// compression: MCAP chunks "", "zstd" or "lz4". Throw OutputError.
std::unique_ptr<StorageWriter> CreateDb3(const std::filesystem::path& file);
std::unique_ptr<StorageWriter> CreateMcap(const std::filesystem::path& file,
                                          const std::string& compression);

}  // namespace ros2
}  // namespace touchcal
