// rosbag2 storage files: SQLite 3 (.db3) through libsqlite3, MCAP through
// src/ros2/mcap.h (src/ros2/storage.h).
#include "src/ros2/storage.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <iterator>
#include <map>

#include "touchcal/errors.h"

namespace touchcal {
namespace ros2 {

namespace fs = std::filesystem;

namespace {

// ---- .db3 -------------------------------------------------------------------

class Statement {
 public:
  Statement(sqlite3* db, const char* sql) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK)
      stmt_ = nullptr;
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  bool ok() const { return stmt_ != nullptr; }
  sqlite3_stmt* get() { return stmt_; }

 private:
  sqlite3_stmt* stmt_ = nullptr;
};

std::string Text(sqlite3_stmt* s, int column) {
  const unsigned char* t = sqlite3_column_text(s, column);
  return t ? std::string(reinterpret_cast<const char*>(t)) : std::string();
}

using Db = std::unique_ptr<sqlite3, int (*)(sqlite3*)>;

// file:PATH?immutable=1 with PATH percent-encoded.
std::string ImmutableUri(const fs::path& file) {
  static const char* hex = "0123456789ABCDEF";
  std::string uri = "file:";
  for (const unsigned char c : file.string()) {
    if (std::isalnum(c) || c == '/' || c == '-' || c == '_' || c == '.' ||
        c == '~') {
      uri += static_cast<char>(c);
    } else {
      uri += '%';
      uri += hex[c >> 4];
      uri += hex[c & 15];
    }
  }
  return uri + "?immutable=1";
}

class Db3Reader : public StorageReader {
 public:
  explicit Db3Reader(const fs::path& file) : source_(file.string()) {
    std::error_code ec;
    fs::path wal = file;
    wal += "-wal";
    if (fs::file_size(wal, ec) > 0 && !ec)
      throw InputError(source_, "",
                       "has a write-ahead log (" + wal.filename().string() +
                           ") that is not merged into it (a recording that "
                           "did not close?); merge it with `sqlite3 " +
                           source_ +
                           " 'PRAGMA wal_checkpoint;'` and import again");
    // Read-only and immutable: no lock, no -shm or -wal file beside it.
    sqlite3* db = nullptr;
    const int rc_open =
        sqlite3_open_v2(ImmutableUri(fs::absolute(file, ec)).c_str(), &db,
                        SQLITE_OPEN_READONLY | SQLITE_OPEN_URI, nullptr);
    db_.reset(db);
    if (rc_open != SQLITE_OK) Fail();
    RequireTable("topics");
    RequireTable("messages");
    Statement s(db_.get(),
                "SELECT id, name, type, serialization_format FROM topics "
                "ORDER BY id");
    if (!s.ok()) Fail();
    int rc;
    while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
      ids_[sqlite3_column_int64(s.get(), 0)] = topics_.size();
      topics_.push_back({Text(s.get(), 1), Text(s.get(), 2), Text(s.get(), 3)});
    }
    if (rc != SQLITE_DONE) Fail();
  }

  const std::vector<StorageTopic>& Topics() const override { return topics_; }

  void Visit(const std::set<std::string>& topics,
             const MessageVisitor& visit) override {
    Statement s(db_.get(),
                "SELECT topic_id, timestamp, data, id FROM messages ORDER BY "
                "timestamp, id");
    if (!s.ok()) Fail();
    int rc;
    while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) Row(s, &topics, visit);
    if (rc != SQLITE_DONE) Fail();
  }

  MessageRef Current() const override { return current_; }

  void Fetch(const MessageRef& ref, const MessageVisitor& visit) override {
    Statement s(db_.get(),
                "SELECT topic_id, timestamp, data, id FROM messages WHERE "
                "id = ?");
    if (!s.ok() ||
        sqlite3_bind_int64(s.get(), 1, static_cast<sqlite3_int64>(ref.at)) !=
            SQLITE_OK)
      Fail();
    if (sqlite3_step(s.get()) != SQLITE_ROW) Fail();
    Row(s, nullptr, visit);
  }

 private:
  // The message of s's row (topic_id, timestamp, data, id) to visit, when
  // topics (all when null) names its topic.
  void Row(Statement& s, const std::set<std::string>* topics,
           const MessageVisitor& visit) {
    auto it = ids_.find(sqlite3_column_int64(s.get(), 0));
    if (it == ids_.end())
      throw InputError(source_, "",
                       "a message names topic id " +
                           std::to_string(sqlite3_column_int64(s.get(), 0)) +
                           ", which the topics table does not have");
    const StorageTopic& topic = topics_[it->second];
    if (topics && !topics->count(topic.name)) return;
    const int64_t t = sqlite3_column_int64(s.get(), 1);
    if (t < 0)
      throw InputError(source_, topic.name,
                       "a message's timestamp is " + std::to_string(t) +
                           " ns, before 1970 (a damaged .db3?)");
    const void* blob = sqlite3_column_blob(s.get(), 2);
    const int n = sqlite3_column_bytes(s.get(), 2);
    current_.at = static_cast<uint64_t>(sqlite3_column_int64(s.get(), 3));
    visit(topic, t, static_cast<const uint8_t*>(blob),
          blob ? static_cast<size_t>(n) : 0);
  }

  // A view (possibly recursive, and slow) or a missing table is refused
  // before any query runs on it.
  void RequireTable(const char* name) {
    Statement s(db_.get(), "SELECT type FROM sqlite_master WHERE name = ?");
    if (!s.ok()) Fail();
    sqlite3_bind_text(s.get(), 1, name, -1, SQLITE_STATIC);
    const int rc = sqlite3_step(s.get());
    if (rc != SQLITE_ROW && rc != SQLITE_DONE) Fail();
    const std::string type = rc == SQLITE_ROW ? Text(s.get(), 0) : "";
    if (type != "table")
      throw InputError(source_, name,
                       type.empty() ? std::string("missing: a rosbag2 .db3 "
                                                  "has a topics and a "
                                                  "messages table")
                                    : "is a " + type +
                                          ", not a table; a rosbag2 .db3 "
                                          "stores its messages in tables");
  }
  [[noreturn]] void Fail() {
    throw InputError(source_, "",
                     std::string("cannot read the bag (truncated or not a "
                                 "rosbag2 .db3?): ") +
                         (db_ ? sqlite3_errmsg(db_.get()) : "cannot open it"));
  }
  std::string source_;
  Db db_{nullptr, &sqlite3_close};
  std::vector<StorageTopic> topics_;
  std::map<int64_t, size_t> ids_;
  MessageRef current_;
};

class Db3Writer : public StorageWriter {
 public:
  explicit Db3Writer(const fs::path& file) : file_(file) {
    sqlite3* db = nullptr;
    const int rc_open =
        sqlite3_open_v2(file.string().c_str(), &db,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
    db_.reset(db);
    if (rc_open != SQLITE_OK) Fail("open");
    Exec(
        "PRAGMA journal_mode=OFF;"
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, "
        "type TEXT NOT NULL, serialization_format TEXT NOT NULL, "
        "offered_qos_profiles TEXT NOT NULL);"
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT "
        "NULL, timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
        "CREATE INDEX timestamp_idx ON messages (timestamp ASC);"
        "BEGIN;");
    if (sqlite3_prepare_v2(db_.get(),
                           "INSERT INTO messages (topic_id, timestamp, data) "
                           "VALUES (?, ?, ?)",
                           -1, &insert_, nullptr) != SQLITE_OK)
      Fail("prepare");
  }
  ~Db3Writer() override { sqlite3_finalize(insert_); }
  void Write(const std::string& topic, const std::string& type, int64_t time_ns,
             const std::vector<uint8_t>& data) override {
    auto it = ids_.find(topic);
    if (it == ids_.end()) {
      const int64_t id = static_cast<int64_t>(ids_.size()) + 1;
      sqlite3_stmt* s = nullptr;
      sqlite3_prepare_v2(db_.get(),
                         "INSERT INTO topics (id, name, type, "
                         "serialization_format, offered_qos_profiles) VALUES "
                         "(?, ?, ?, 'cdr', '')",
                         -1, &s, nullptr);
      sqlite3_bind_int64(s, 1, id);
      sqlite3_bind_text(s, 2, topic.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 3, type.c_str(), -1, SQLITE_TRANSIENT);
      const int rc = sqlite3_step(s);
      sqlite3_finalize(s);
      if (rc != SQLITE_DONE) Fail("insert a topic");
      it = ids_.emplace(topic, id).first;
    }
    sqlite3_reset(insert_);
    sqlite3_bind_int64(insert_, 1, it->second);
    sqlite3_bind_int64(insert_, 2, time_ns);
    sqlite3_bind_blob64(insert_, 3, data.data(), data.size(), SQLITE_TRANSIENT);
    if (sqlite3_step(insert_) != SQLITE_DONE) Fail("insert a message");
  }
  void Close() override { Exec("COMMIT;"); }

 private:
  void Exec(const char* sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_.get(), sql, nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string e = err ? err : "?";
      sqlite3_free(err);
      throw OutputError("cannot write " + file_.string() + ": " + e);
    }
  }
  [[noreturn]] void Fail(const char* what) {
    throw OutputError("cannot write " + file_.string() + " (" + what + "): " +
                      (db_ ? sqlite3_errmsg(db_.get()) : "no database"));
  }
  fs::path file_;
  Db db_{nullptr, &sqlite3_close};
  sqlite3_stmt* insert_ = nullptr;
  std::map<std::string, int64_t> ids_;
};

// ---- MCAP ------------------------------------------------------------------

// The file mapped read-only (its pages are the page cache's, not the
// process's).
class MappedFile {
 public:
  explicit MappedFile(const fs::path& file) {
    const std::string source = file.string();
    const int fd = ::open(source.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw InputError(source, "", "cannot be opened");
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
      ::close(fd);
      throw InputError(source, "", "cannot be read");
    }
    size_ = static_cast<size_t>(st.st_size);
    if (size_ > 0) {
      void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
      if (p == MAP_FAILED) {
        ::close(fd);
        throw InputError(source, "", "cannot be read (mmap failed)");
      }
      data_ = static_cast<const uint8_t*>(p);
    }
    ::close(fd);
  }
  ~MappedFile() {
    if (data_) ::munmap(const_cast<uint8_t*>(data_), size_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  const uint8_t* data() const { return data_ ? data_ : &empty_; }
  size_t size() const { return size_; }

 private:
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
  uint8_t empty_ = 0;
};

// Reads the file twice: for its channels (here), then for the messages of
// the topics asked for (Visit), decompressing one chunk at a time.
class McapReader : public StorageReader {
 public:
  McapReader(const fs::path& file, const McapLimits& limits)
      : source_(file.string()), file_(file), limits_(limits) {
    const McapIndex index =
        IndexMcap(file_.data(), file_.size(), source_, limits_);
    for (const auto& [id, c] : index.channels) {
      slot_[id] = topics_.size();
      topics_.push_back({c.topic, index.TypeOf(c), c.message_encoding});
    }
  }
  const std::vector<StorageTopic>& Topics() const override { return topics_; }
  void Visit(const std::set<std::string>& topics,
             const MessageVisitor& visit) override {
    McapIndex index = IndexMcap(
        file_.data(), file_.size(), source_, limits_, [&](uint16_t id) {
          return topics.count(topics_[slot_.at(id)].name) > 0;
        });
    std::stable_sort(
        index.messages.begin(), index.messages.end(),
        [](const auto& a, const auto& b) { return a.log_time < b.log_time; });
    // Chunks whose messages interleave in time are decompressed again; at
    // most max_file_bytes more than once each.
    uint64_t budget = limits_.max_file_bytes;
    for (const McapChunkRef& c : index.chunks) budget += c.size;
    size_t cached = McapMessageRef::kInFile;
    std::vector<uint8_t> chunk;
    chunks_ = index;  // for Fetch: the chunks
    chunks_.messages.clear();
    for (const McapMessageRef& m : index.messages) {
      if (m.chunk != cached && m.chunk != McapMessageRef::kInFile &&
          !index.chunks[m.chunk].compression.empty()) {
        const uint64_t size = index.chunks[m.chunk].size;
        if (size > budget) Interleaved();
        budget -= size;
      }
      current_ = {m.chunk, m.offset, m.size, m.channel_id};
      visit(topics_[slot_.at(m.channel_id)], m.log_time,
            Records(m.chunk, &cached, &chunk) + m.offset, m.size);
    }
  }

  MessageRef Current() const override { return current_; }

  void Fetch(const MessageRef& ref, const MessageVisitor& visit) override {
    size_t cached = McapMessageRef::kInFile;
    std::vector<uint8_t> chunk;
    const uint8_t* base = Records(ref.at, &cached, &chunk);
    visit(topics_[slot_.at(ref.channel)], 0, base + ref.offset, ref.size);
  }

 private:
  // Where the messages of chunk i are (the file for kInFile or an
  // uncompressed chunk; else *chunk, decompressed unless *cached is i).
  const uint8_t* Records(size_t i, size_t* cached,
                         std::vector<uint8_t>* chunk) {
    if (i == McapMessageRef::kInFile) return file_.data();
    const McapChunkRef& c = chunks_.chunks[i];
    if (c.compression.empty()) return file_.data() + c.records;
    if (i != *cached) {
      *chunk = std::vector<uint8_t>();
      *chunk = DecompressChunk(file_.data(), chunks_, i, source_);
      *cached = i;
    }
    return chunk->data();
  }

  [[noreturn]] void Interleaved() const {
    throw InputError(
        source_, "",
        "the messages of its chunks interleave in time so much "
        "that reading them in time order would decompress more "
        "than " +
            std::to_string(limits_.max_file_bytes) +
            " bytes again (docs/robustness.md, \"Limits\"); "
            "rewrite it in time order (e.g. with ros2 bag convert)");
  }
  std::string source_;
  MappedFile file_;
  McapLimits limits_;
  std::vector<StorageTopic> topics_;
  std::map<uint16_t, size_t> slot_;
  McapIndex chunks_;  // the last Visit's, without its messages
  MessageRef current_;
};

class McapFileWriter : public StorageWriter {
 public:
  McapFileWriter(const fs::path& file, const std::string& compression)
      : file_(file), writer_(compression) {}
  void Write(const std::string& topic, const std::string& type, int64_t time_ns,
             const std::vector<uint8_t>& data) override {
    writer_.Write(writer_.Channel(topic, type), time_ns, data);
  }
  void Close() override {
    const std::vector<uint8_t> bytes = writer_.Finish();
    std::ofstream out(file_, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) throw OutputError("cannot write " + file_.string());
  }

 private:
  fs::path file_;
  McapWriter writer_;
};

}  // namespace

std::unique_ptr<StorageReader> OpenDb3(const fs::path& file) {
  return std::make_unique<Db3Reader>(file);
}

std::unique_ptr<StorageReader> OpenMcap(const fs::path& file,
                                        const McapLimits& limits) {
  return std::make_unique<McapReader>(file, limits);
}

std::unique_ptr<StorageWriter> CreateDb3(const fs::path& file) {
  return std::make_unique<Db3Writer>(file);
}

std::unique_ptr<StorageWriter> CreateMcap(const fs::path& file,
                                          const std::string& compression) {
  if (compression != "" && compression != "zstd" && compression != "lz4")
    throw std::invalid_argument("MCAP compression '" + compression +
                                "': expected '', zstd or lz4");
  return std::make_unique<McapFileWriter>(file, compression);
}

}  // namespace ros2
}  // namespace touchcal
