// MCAP records from memory, and the test writer (src/ros2/mcap.h).
#include "src/ros2/mcap.h"

#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <stdexcept>

#include "touchcal/errors.h"

namespace touchcal {
namespace ros2 {

namespace {

constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum Op : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kDataEnd = 0x0F,
};

std::string Hex(unsigned v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%02x", v);
  return buf;
}

// Where a record is, for messages: built only when one is needed (a file
// may hold millions of records).
struct Where {
  const std::string* prefix;  // "" or "the chunk at byte N: "
  size_t at;                  // the record's offset
  int op;                     // -1 before the opcode is read
  std::string Text() const {
    return *prefix + "the record at byte " + std::to_string(at) +
           (op >= 0 ? " (opcode " + Hex(static_cast<unsigned>(op)) + ")" : "");
  }
};

// Little-endian fields of one record's content, bounded by its length.
class Cursor {
 public:
  Cursor(const uint8_t* data, size_t size, const std::string& source,
         Where where)
      : data_(data), size_(size), source_(source), where_(where) {}

  uint64_t Uint(size_t bytes, const char* field) {
    Need(bytes, field);
    uint64_t v = 0;
    for (size_t i = 0; i < bytes; ++i) v |= uint64_t{data_[pos_ + i]} << 8 * i;
    pos_ += bytes;
    return v;
  }
  uint16_t U16(const char* f) { return static_cast<uint16_t>(Uint(2, f)); }
  uint32_t U32(const char* f) { return static_cast<uint32_t>(Uint(4, f)); }
  uint64_t U64(const char* f) { return Uint(8, f); }
  int64_t Time(const char* f) {
    const uint64_t t = U64(f);
    if (t > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()))
      Fail(std::string(f) + " is " + std::to_string(t) +
           " ns, beyond the year 2262");
    return static_cast<int64_t>(t);
  }
  // A byte range of length n at the cursor.
  const uint8_t* Take(uint64_t n, const char* field) {
    Need(n, field);
    const uint8_t* p = data_ + pos_;
    pos_ += static_cast<size_t>(n);
    return p;
  }
  std::string String(const char* field) {
    const uint32_t n = U32(field);
    const uint8_t* p = Take(n, field);
    return std::string(reinterpret_cast<const char*>(p), n);
  }
  size_t Left() const { return size_ - pos_; }
  void SetOp(uint8_t op) { where_.op = op; }
  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError(source_, "",
                     "cannot read the bag (truncated or not an MCAP file?): " +
                         where_.Text() + ": " + what);
  }

 private:
  void Need(uint64_t n, const char* field) const {
    if (n > size_ - pos_)
      Fail(std::string(field) + " needs " + std::to_string(n) +
           " bytes, but only " + std::to_string(size_ - pos_) + " are left");
  }
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  const std::string& source_;
  Where where_;
};

std::string Zstd(const uint8_t* src, uint64_t n, std::vector<uint8_t>* dst) {
  const size_t r = ZSTD_decompress(dst->data(), dst->size(), src, n);
  if (ZSTD_isError(r)) return ZSTD_getErrorName(r);
  if (r != dst->size()) return "it holds " + std::to_string(r) + " bytes";
  return "";
}

std::string Lz4(const uint8_t* src, uint64_t n, std::vector<uint8_t>* dst) {
  LZ4F_dctx* raw = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION)))
    return "no lz4 context";
  std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> ctx(
      raw, &LZ4F_freeDecompressionContext);
  size_t in = 0, out = 0;
  while (true) {
    size_t in_size = static_cast<size_t>(n) - in;
    size_t out_size = dst->size() - out;
    const size_t r = LZ4F_decompress(ctx.get(), dst->data() + out, &out_size,
                                     src + in, &in_size, nullptr);
    if (LZ4F_isError(r)) return LZ4F_getErrorName(r);
    in += in_size;
    out += out_size;
    if (r == 0) {  // a frame ended; another may follow
      if (in == n) break;
      continue;
    }
    if (in == n) return "the lz4 frame is cut short";
    if (in_size == 0 && out_size == 0)
      return "it holds more than the declared size";
  }
  if (out != dst->size()) return "it holds " + std::to_string(out) + " bytes";
  return "";
}

[[noreturn]] void ChunkFails(const McapChunkRef& c, const std::string& source,
                             const std::string& what) {
  throw InputError(source, "",
                   "cannot read the bag (truncated or not an MCAP file?): "
                   "the record at byte " +
                       std::to_string(c.at) + " (opcode " + Hex(kChunk) +
                       "): " + what);
}

void CheckCrc(const uint8_t* plain, const McapChunkRef& c,
              const std::string& source) {
  if (c.crc != 0 && Crc32(plain, static_cast<size_t>(c.size)) != c.crc)
    ChunkFails(c, source,
               "the chunk's CRC does not match its records (corrupt file?)");
}

// The records of a compressed chunk c (whose compression is known and whose
// size is within the limits), decompressed and checked against its CRC.
std::vector<uint8_t> Decompress(const uint8_t* file, const McapChunkRef& c,
                                const std::string& source) {
  std::vector<uint8_t> dst(static_cast<size_t>(c.size));
  const std::string bad = c.compression == "zstd"
                              ? Zstd(file + c.records, c.n, &dst)
                              : Lz4(file + c.records, c.n, &dst);
  if (!bad.empty())
    ChunkFails(c, source,
               "the " + c.compression + " chunk does not decompress to its " +
                   std::to_string(c.size) + " bytes: " + bad);
  CheckCrc(dst.data(), c, source);
  return dst;
}

class Parser {
 public:
  Parser(McapIndex* out, const uint8_t* file, const std::string& source,
         const McapLimits& limits, const std::function<bool(uint16_t)>& keep)
      : out_(out), file_(file), source_(source), limits_(limits), keep_(keep) {}

  // The records in [data, data + size); chunk: the index of the chunk they
  // are the records of, or kInFile (then data is the file + base, and
  // prefix is ""). Returns the position after the Footer, or size when the
  // end is reached without one.
  size_t Records(const uint8_t* data, size_t size, size_t base,
                 const std::string& prefix, size_t chunk) {
    const bool in_chunk = chunk != McapMessageRef::kInFile;
    size_t pos = 0;
    while (pos < size) {
      Cursor head(data + pos, size - pos, source_, {&prefix, base + pos, -1});
      const uint8_t op = static_cast<uint8_t>(head.Uint(1, "its opcode"));
      head.SetOp(op);
      const uint64_t length = head.U64("its length");
      const uint8_t* content = head.Take(length, "its content");
      Cursor c(content, static_cast<size_t>(length), source_,
               {&prefix, base + pos, op});
      const size_t at = base + pos;
      pos += 9 + static_cast<size_t>(length);
      switch (op) {
        case kSchema:
          Schema(&c);
          break;
        case kChannel:
          Channel(&c);
          break;
        case kMessage:
          Message(&c, static_cast<size_t>(content - data) + base, chunk);
          break;
        case kChunk:
          if (!in_chunk) Chunk(&c, at);
          break;
        case kFooter:
          if (!in_chunk) return pos;
          break;
        default:  // Header, indexes, statistics, attachments, unknown: skip
          break;
      }
    }
    return size;
  }

 private:
  void Schema(Cursor* c) {
    McapSchema s;
    s.id = c->U16("the schema id");
    s.name = c->String("the schema name");
    s.encoding = c->String("the schema encoding");
    const uint32_t n = c->U32("the schema data length");
    c->Take(n, "the schema data");
    if (s.id == 0) c->Fail("schema id 0 is reserved (no schema)");
    auto [it, added] = out_->schemas.emplace(s.id, s);
    if (!added &&
        (it->second.name != s.name || it->second.encoding != s.encoding))
      c->Fail("schema " + std::to_string(s.id) + " is defined twice, as " +
              it->second.name + " and as " + s.name);
  }
  void Channel(Cursor* c) {
    McapChannel ch;
    ch.id = c->U16("the channel id");
    ch.schema_id = c->U16("the channel's schema id");
    ch.topic = c->String("the channel topic");
    ch.message_encoding = c->String("the channel's message encoding");
    const uint32_t n = c->U32("the channel metadata length");
    c->Take(n, "the channel metadata");
    auto [it, added] = out_->channels.emplace(ch.id, ch);
    if (!added &&
        (it->second.topic != ch.topic || it->second.schema_id != ch.schema_id ||
         it->second.message_encoding != ch.message_encoding))
      c->Fail("channel " + std::to_string(ch.id) + " is defined twice, as " +
              it->second.topic + " and as " + ch.topic);
  }
  // start: the offset of the message's content in the file or the chunk
  // (its data follows a 22-byte header).
  void Message(Cursor* c, size_t start, size_t chunk) {
    McapMessageRef m;
    m.channel_id = c->U16("the message's channel id");
    c->U32("the message sequence");
    m.log_time = c->Time("the message log time");
    c->Time("the message publish time");
    m.size = c->Left();
    m.chunk = chunk;
    m.offset = start + 22;
    if (!out_->channels.count(m.channel_id))
      c->Fail("a message on channel " + std::to_string(m.channel_id) +
              ", which no Channel record before it defines");
    if (keep_ && keep_(m.channel_id)) out_->messages.push_back(m);
  }
  void Chunk(Cursor* c, size_t at) {
    McapChunkRef ref;
    ref.at = at;
    c->Time("the chunk's message start time");
    c->Time("the chunk's message end time");
    ref.size = c->U64("the chunk's uncompressed size");
    ref.crc = c->U32("the chunk's uncompressed CRC");
    ref.compression = c->String("the chunk's compression");
    ref.n = static_cast<size_t>(c->U64("the chunk's records length"));
    ref.records =
        static_cast<size_t>(c->Take(ref.n, "the chunk's records") - file_);
    const std::string chunk = "the chunk at byte " + std::to_string(at);
    if (ref.size > limits_.max_chunk_bytes)
      throw InputError(source_, "",
                       chunk + " declares " + std::to_string(ref.size) +
                           " uncompressed bytes, more than the limit of " +
                           std::to_string(limits_.max_chunk_bytes) +
                           " for one chunk (docs/robustness.md, \"Limits\")");
    total_ += ref.size;
    if (total_ > limits_.max_file_bytes)
      throw InputError(
          source_, "",
          "the chunks up to " + chunk + " declare " + std::to_string(total_) +
              " uncompressed bytes, more than the limit of " +
              std::to_string(limits_.max_file_bytes) +
              " for one file (docs/robustness.md, \"Limits\"); split the "
              "recording (ros2 bag record --max-bag-size)");
    if (ref.compression.empty()) {
      if (ref.n != ref.size)
        c->Fail("an uncompressed chunk of " + std::to_string(ref.n) +
                " bytes declares " + std::to_string(ref.size));
    } else if (ref.compression != "zstd" && ref.compression != "lz4") {
      throw InputError(
          source_, "",
          "a chunk at byte " + std::to_string(at) + " is compressed with '" +
              ref.compression +
              "'; touchcal reads uncompressed, zstd and lz4 chunks");
    }
    const size_t index = out_->chunks.size();
    out_->chunks.push_back(ref);
    const std::string prefix = "the chunk at byte " + std::to_string(at) + ": ";
    if (ref.compression.empty()) {
      CheckCrc(file_ + ref.records, ref, source_);
      Records(file_ + ref.records, ref.n, 0, prefix, index);
    } else {
      const std::vector<uint8_t> plain = Decompress(file_, ref, source_);
      Records(plain.data(), plain.size(), 0, prefix, index);
    }
  }

  McapIndex* out_;
  const uint8_t* file_;
  const std::string& source_;
  const McapLimits& limits_;
  const std::function<bool(uint16_t)>& keep_;
  uint64_t total_ = 0;
};

void Put(std::vector<uint8_t>* out, uint64_t v, size_t bytes) {
  for (size_t i = 0; i < bytes; ++i)
    out->push_back(static_cast<uint8_t>(v >> 8 * i));
}
void PutString(std::vector<uint8_t>* out, const std::string& s) {
  Put(out, s.size(), 4);
  out->insert(out->end(), s.begin(), s.end());
}
void PutRecord(std::vector<uint8_t>* out, uint8_t op,
               const std::vector<uint8_t>& content) {
  out->push_back(op);
  Put(out, content.size(), 8);
  out->insert(out->end(), content.begin(), content.end());
}

}  // namespace

std::string McapContents::TypeOf(const McapChannel& c) const {
  auto it = schemas.find(c.schema_id);
  return it == schemas.end() ? std::string() : it->second.name;
}

std::string McapIndex::TypeOf(const McapChannel& c) const {
  auto it = schemas.find(c.schema_id);
  return it == schemas.end() ? std::string() : it->second.name;
}

uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc) {
  static const auto table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  crc = ~crc;
  for (size_t i = 0; i < size; ++i)
    crc = table[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

McapIndex IndexMcap(const uint8_t* data, size_t size, const std::string& source,
                    const McapLimits& limits,
                    const std::function<bool(uint16_t)>& keep) {
  if (size < 8 || std::memcmp(data, kMagic, 8) != 0)
    throw InputError(source, "",
                     "cannot read the bag (truncated or not an MCAP file?): "
                     "it does not start with the MCAP magic");
  McapIndex out;
  Parser parser(&out, data, source, limits, keep);
  const size_t end =
      8 + parser.Records(data + 8, size - 8, 8, "", McapMessageRef::kInFile);
  if (end >= size || size - end < 8 || std::memcmp(data + end, kMagic, 8) != 0)
    throw InputError(source, "",
                     "cannot read the bag (truncated or not an MCAP file?): "
                     "it does not end with a Footer record and the MCAP "
                     "magic (a recording that did not close?)");
  for (const auto& [id, c] : out.channels)
    if (c.schema_id != 0 && !out.schemas.count(c.schema_id))
      throw InputError(source, c.topic,
                       "channel " + std::to_string(id) + " names schema " +
                           std::to_string(c.schema_id) +
                           ", which the file does not define");
  return out;
}

std::vector<uint8_t> DecompressChunk(const uint8_t* data,
                                     const McapIndex& index, size_t i,
                                     const std::string& source) {
  const McapChunkRef& c = index.chunks.at(i);
  if (c.compression.empty())
    return std::vector<uint8_t>(data + c.records, data + c.records + c.n);
  return Decompress(data, c, source);
}

McapContents ReadMcap(const uint8_t* data, size_t size,
                      const std::string& source, const McapLimits& limits) {
  McapIndex index =
      IndexMcap(data, size, source, limits, [](uint16_t) { return true; });
  McapContents out;
  out.schemas = std::move(index.schemas);
  out.channels = std::move(index.channels);
  std::vector<const uint8_t*> base;
  for (size_t i = 0; i < index.chunks.size(); ++i) {
    out.chunks.push_back(DecompressChunk(data, index, i, source));
    base.push_back(out.chunks.back().data());
  }
  for (const McapMessageRef& r : index.messages) {
    const uint8_t* b =
        r.chunk == McapMessageRef::kInFile ? data : base[r.chunk];
    out.messages.push_back({r.channel_id, r.log_time, b + r.offset, r.size});
  }
  return out;
}

McapWriter::McapWriter(std::string compression, size_t chunk_bytes,
                       bool chunk_crc)
    : compression_(std::move(compression)),
      chunk_bytes_(chunk_bytes),
      chunk_crc_(chunk_crc) {
  out_.assign(kMagic, kMagic + 8);
  std::vector<uint8_t> header;
  PutString(&header, "ros2");
  PutString(&header, "touchcal");
  PutRecord(&out_, kHeader, header);
}

uint16_t McapWriter::Channel(const std::string& topic,
                             const std::string& type) {
  auto it = channels_.find(topic);
  if (it != channels_.end()) return it->second;
  uint16_t schema = 0;
  auto s = schemas_.find(type);
  if (s == schemas_.end()) {
    schema = static_cast<uint16_t>(schemas_.size() + 1);
    schemas_[type] = schema;
    std::vector<uint8_t> r;
    Put(&r, schema, 2);
    PutString(&r, type);
    PutString(&r, "ros2msg");
    Put(&r, 0, 4);  // no definition text: readers here dispatch on the name
    definitions_.push_back({});
    PutRecord(&definitions_.back(), kSchema, r);
    PutRecord(&out_, kSchema, r);
  } else {
    schema = s->second;
  }
  const uint16_t id = static_cast<uint16_t>(channels_.size() + 1);
  channels_[topic] = id;
  std::vector<uint8_t> r;
  Put(&r, id, 2);
  Put(&r, schema, 2);
  PutString(&r, topic);
  PutString(&r, "cdr");
  std::vector<uint8_t> meta;
  PutString(&meta, "offered_qos_profiles");
  PutString(&meta, "");
  Put(&r, meta.size(), 4);
  r.insert(r.end(), meta.begin(), meta.end());
  definitions_.push_back({});
  PutRecord(&definitions_.back(), kChannel, r);
  FlushChunk();  // the channel precedes the messages on it
  PutRecord(&out_, kChannel, r);
  return id;
}

void McapWriter::Write(uint16_t channel, int64_t log_time,
                       const std::vector<uint8_t>& data) {
  if (chunk_.empty()) chunk_start_ = chunk_end_ = log_time;
  chunk_start_ = std::min(chunk_start_, log_time);
  chunk_end_ = std::max(chunk_end_, log_time);
  std::vector<uint8_t> r;
  Put(&r, channel, 2);
  Put(&r, sequence_++, 4);
  Put(&r, static_cast<uint64_t>(log_time), 8);
  Put(&r, static_cast<uint64_t>(log_time), 8);
  r.insert(r.end(), data.begin(), data.end());
  PutRecord(&chunk_, kMessage, r);
  if (chunk_.size() >= chunk_bytes_) FlushChunk();
}

void McapWriter::FlushChunk() {
  if (chunk_.empty()) return;
  std::vector<uint8_t> packed;
  if (compression_ == "zstd") {
    packed.resize(ZSTD_compressBound(chunk_.size()));
    const size_t n = ZSTD_compress(packed.data(), packed.size(), chunk_.data(),
                                   chunk_.size(), 3);
    if (ZSTD_isError(n))
      throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
    packed.resize(n);
  } else if (compression_ == "lz4") {
    packed.resize(LZ4F_compressFrameBound(chunk_.size(), nullptr));
    const size_t n = LZ4F_compressFrame(packed.data(), packed.size(),
                                        chunk_.data(), chunk_.size(), nullptr);
    if (LZ4F_isError(n))
      throw std::runtime_error(std::string("lz4: ") + LZ4F_getErrorName(n));
    packed.resize(n);
  } else {
    packed = chunk_;
  }
  std::vector<uint8_t> r;
  Put(&r, static_cast<uint64_t>(chunk_start_), 8);
  Put(&r, static_cast<uint64_t>(chunk_end_), 8);
  Put(&r, chunk_.size(), 8);
  Put(&r, chunk_crc_ ? Crc32(chunk_.data(), chunk_.size()) : 0, 4);
  PutString(&r, compression_);
  Put(&r, packed.size(), 8);
  r.insert(r.end(), packed.begin(), packed.end());
  const size_t offset = out_.size();
  PutRecord(&out_, kChunk, r);
  std::vector<uint8_t> index;
  Put(&index, static_cast<uint64_t>(chunk_start_), 8);
  Put(&index, static_cast<uint64_t>(chunk_end_), 8);
  Put(&index, offset, 8);
  Put(&index, out_.size() - offset, 8);
  Put(&index, 0, 4);  // no message indexes
  Put(&index, 0, 8);
  PutString(&index, compression_);
  Put(&index, packed.size(), 8);
  Put(&index, chunk_.size(), 8);
  chunk_indexes_.push_back({});
  PutRecord(&chunk_indexes_.back(), kChunkIndex, index);
  chunk_.clear();
}

std::vector<uint8_t> McapWriter::Finish() {
  FlushChunk();
  std::vector<uint8_t> data_end;
  Put(&data_end, 0, 4);  // no data section CRC
  PutRecord(&out_, kDataEnd, data_end);
  const size_t summary_start = out_.size();
  for (const auto& r : definitions_)
    out_.insert(out_.end(), r.begin(), r.end());
  for (const auto& r : chunk_indexes_)
    out_.insert(out_.end(), r.begin(), r.end());
  std::vector<uint8_t> footer;
  Put(&footer, summary_start, 8);
  Put(&footer, 0, 8);  // no summary offsets
  Put(&footer, 0, 4);  // no summary CRC
  PutRecord(&out_, kFooter, footer);
  out_.insert(out_.end(), kMagic, kMagic + 8);
  return std::move(out_);
}

}  // namespace ros2
}  // namespace touchcal
