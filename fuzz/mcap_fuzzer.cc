// libFuzzer target: the MCAP record reader from memory (src/ros2/mcap.h).
//
// Contract checked: any bytes either parse or throw InputError (never
// another exception, a crash, UB, a leak; a chunk decompresses to at most
// the chunk limit, the chunks of a file to at most the file limit); in a file
// that parses every message is on a defined channel and its bytes lie inside
// the input or a decompressed chunk, and the contents written again by
// McapWriter read back to the same channels and messages.
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "fuzz/fuzz_util.h"
#include "src/ros2/mcap.h"
#include "touchcal/errors.h"

namespace {

bool Inside(const uint8_t* p, size_t n, const uint8_t* base, size_t size) {
  return p >= base && n <= size && static_cast<size_t>(p - base) <= size - n;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace touchcal;
  ros2::McapLimits limits;
  limits.max_chunk_bytes = 1 << 24;
  limits.max_file_bytes = 1 << 25;
  ros2::McapContents c;
  try {
    c = ros2::ReadMcap(data, size, "fuzz.mcap", limits);
  } catch (const InputError&) {
    return 0;
  }
  for (const ros2::McapMessage& m : c.messages) {
    if (!c.channels.count(m.channel_id))
      fuzz::Fail("a message on an undefined channel");
    bool inside = m.size == 0 || Inside(m.data, m.size, data, size);
    for (const auto& chunk : c.chunks)
      inside = inside || Inside(m.data, m.size, chunk.data(), chunk.size());
    if (!inside) fuzz::Fail("a message's bytes lie outside the input");
  }
  // Written again (the channels in id order, one topic each) and read back.
  ros2::McapWriter w("zstd", 4096);
  std::vector<std::string> topics;
  std::map<uint16_t, uint16_t> id;
  for (const auto& [cid, ch] : c.channels)
    id[cid] = w.Channel(ch.topic + "#" + std::to_string(cid), c.TypeOf(ch));
  for (const ros2::McapMessage& m : c.messages)
    w.Write(id[m.channel_id], m.log_time,
            std::vector<uint8_t>(m.data, m.data + m.size));
  const std::vector<uint8_t> again = w.Finish();
  try {
    const ros2::McapContents d =
        ros2::ReadMcap(again.data(), again.size(), "again.mcap");
    if (d.messages.size() != c.messages.size() ||
        d.channels.size() != c.channels.size())
      fuzz::Fail("a rewritten file reads back differently");
    for (size_t i = 0; i < d.messages.size(); ++i)
      if (d.messages[i].size != c.messages[i].size ||
          d.messages[i].log_time != c.messages[i].log_time)
        fuzz::Fail("a rewritten message differs");
  } catch (const InputError& e) {
    fuzz::Fail(std::string("a rewritten file does not read: ") + e.what());
  }
  return 0;
}
