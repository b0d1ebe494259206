// Hostile rosbag2 inputs (issue 25, docs/robustness.md): MCAP chunks that
// declare more than the limits, chunks read one at a time, metadata.yaml
// as a bounded text input naming each storage file once, and .db3 files
// opened read-only, immutable, as tables. Each refusal is an InputError
// naming the file and the field; memory is checked in a child process
// whose address space is limited (RunBounded), so that a regression fails
// instead of exhausting the machine.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <cstdint>
#include <fstream>
#include <limits>

#include "src/ros2/cdr.h"
#include "src/ros2/mcap.h"
#include "src/ros2/ros2_messages.h"
#include "src/ros2/storage.h"
#include "tests/test_util.h"
#include "touchcal/errors.h"
#include "touchcal/plan.h"
#include "touchcal/rosbag2.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<uint8_t>;

constexpr uint64_t kMiB = uint64_t{1} << 20;

Bytes Le(uint64_t v, size_t n) {
  Bytes b;
  for (size_t i = 0; i < n; ++i)
    b.push_back(i < 8 ? static_cast<uint8_t>(v >> 8 * i) : uint8_t{0});
  return b;
}
void Append(Bytes* out, const Bytes& b) {
  out->insert(out->end(), b.begin(), b.end());
}
Bytes Str(const std::string& s) {
  Bytes b = Le(s.size(), 4);
  b.insert(b.end(), s.begin(), s.end());
  return b;
}
Bytes Record(uint8_t op, const Bytes& content) {
  Bytes b = {op};
  Append(&b, Le(content.size(), 8));
  Append(&b, content);
  return b;
}

// A zstd frame of `raw` followed by `zeros` zero bytes: one raw block, then
// RLE blocks of 128 KiB (4 bytes each), so that gigabytes fit in kilobytes.
Bytes ZstdFrame(const Bytes& raw, uint64_t zeros) {
  constexpr uint64_t kBlock = 128 << 10;
  Bytes f = {0x28, 0xB5, 0x2F, 0xFD, 0xC0, 0x38};  // magic, 8-byte size, 128K
  Append(&f, Le(raw.size() + zeros, 8));
  auto block = [&](uint64_t type, uint64_t size, bool last) {
    Append(&f, Le((size << 3) | (type << 1) | (last ? 1 : 0), 3));
  };
  if (!raw.empty()) {
    block(0, raw.size(), zeros == 0);
    Append(&f, raw);
  }
  for (uint64_t done = 0; done < zeros;) {
    const uint64_t n = std::min(kBlock, zeros - done);
    done += n;
    block(1, n, done == zeros);
    f.push_back(0);
  }
  return f;
}

// The zstd frame of records followed by one record of an unknown opcode
// (skipped by readers) whose zero content fills the chunk to size bytes.
Bytes PaddedChunkRecords(Bytes records, uint64_t size) {
  const uint64_t pad = size - records.size() - 9;
  records.push_back(0x80);
  Append(&records, Le(pad, 8));
  return ZstdFrame(records, pad);
}

// A Chunk record of `size` uncompressed bytes (no CRC).
Bytes Chunk(uint64_t size, const std::string& compression,
            const Bytes& records) {
  Bytes c = Le(0, 8);
  Append(&c, Le(0, 8));
  Append(&c, Le(size, 8));
  Append(&c, Le(0, 4));
  Append(&c, Str(compression));
  Append(&c, Le(records.size(), 8));
  Append(&c, records);
  return Record(0x06, c);
}

// Schema 1 and channel 1 on topic /t (type sensor_msgs/msg/Joy).
Bytes Definitions() {
  Bytes s = Le(1, 2);
  Append(&s, Str(ros2::kJoy));
  Append(&s, Str("ros2msg"));
  Append(&s, Le(0, 4));
  Bytes c = Le(1, 2);
  Append(&c, Le(1, 2));
  Append(&c, Str("/t"));
  Append(&c, Str("cdr"));
  Append(&c, Le(0, 4));
  Bytes out = Record(0x03, s);
  Append(&out, Record(0x04, c));
  return out;
}

Bytes MessageRecord(int64_t time, const Bytes& data) {
  Bytes m = Le(1, 2);
  Append(&m, Le(0, 4));
  Append(&m, Le(static_cast<uint64_t>(time), 8));
  Append(&m, Le(static_cast<uint64_t>(time), 8));
  Append(&m, data);
  return Record(0x05, m);
}

// Magic, Header, the records, DataEnd, Footer, magic.
Bytes Mcap(const std::vector<Bytes>& records) {
  const uint8_t magic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
  Bytes out(magic, magic + 8);
  Bytes header = Str("ros2");
  Append(&header, Str("test"));
  Append(&out, Record(0x01, header));
  for (const Bytes& r : records) Append(&out, r);
  Append(&out, Record(0x0F, Le(0, 4)));
  Append(&out, Record(0x02, Le(0, 20)));
  out.insert(out.end(), magic, magic + 8);
  return out;
}

void WriteBytes(const fs::path& file, const Bytes& b) {
  std::ofstream out(file, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()),
            static_cast<std::streamsize>(b.size()));
}

int Refuses(const std::function<void()>& f,
            const std::vector<std::string>& expect) {
  return ThrowsWith<InputError>(f, expect);
}

// ---- MCAP: limits and one chunk at a time -----------------------------------

TEST(McapLimits, AZstdBombIsRefusedBeforeItIsDecompressed) {
  TempDir dir;
  const fs::path bag = dir.path() / "bomb.mcap";
  const uint64_t two_gib = uint64_t{2} << 30;
  const Bytes file =
      Mcap({Definitions(), Chunk(two_gib, "zstd", ZstdFrame({}, two_gib))});
  ASSERT_LT(file.size(), 100000u);  // 2 GiB of zeros in 64 KiB
  WriteBytes(bag, file);
  const auto start = std::chrono::steady_clock::now();
  const int code = RunBounded(
      [&] {
        return Refuses(
            [&] { ros2::OpenMcap(bag); },
            {bag.string() + ": ",
             "the chunk at byte 112 declares 2147483648 uncompressed bytes, "
             "more than the limit of 268435456 for one chunk"});
      },
      256 * kMiB, 30);
  EXPECT_EQ(code, 0);
  EXPECT_LT(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count(),
      5.0);
}

TEST(McapLimits, TheChunksOfAFileAreBoundedTogether) {
  // Three chunks, each within the chunk limit, over the file limit
  // (small limits here; 256 MiB and 4 GiB by default).
  Bytes records;
  for (int i = 0; i < 3; ++i)
    Append(&records, Chunk(kMiB, "zstd", PaddedChunkRecords({}, kMiB)));
  const Bytes file = Mcap({Definitions(), records});
  ros2::McapLimits limits;
  limits.max_chunk_bytes = kMiB;
  limits.max_file_bytes = 2 * kMiB + 1;
  EXPECT_EQ(
      Refuses(
          [&] { ros2::IndexMcap(file.data(), file.size(), "f.mcap", limits); },
          {"f.mcap: ",
           "declare 3145728 "
           "uncompressed bytes, more than the limit of "
           "2097153 for one file"}),
      0);
  limits.max_file_bytes = 3 * kMiB;
  EXPECT_NO_THROW(ros2::IndexMcap(file.data(), file.size(), "f.mcap", limits));
  EXPECT_EQ(ros2::kMaxMcapChunkBytes, 256 * kMiB);
  EXPECT_EQ(ros2::kMaxMcapFileBytes, 4096 * kMiB);
}

TEST(McapLimits, ChunksAreDecompressedOneAtATime) {
  // Six zstd chunks of 24 MiB, each one Joy message and padding: a
  // reader that kept every chunk would need 144 MiB.
  TempDir dir;
  const fs::path bag = dir.path() / "six.mcap";
  std::vector<Bytes> records = {Definitions()};
  const Bytes joy = ros2::Encode(ros2::JoyMsg(true));
  for (int i = 0; i < 6; ++i) {
    const Bytes m = MessageRecord(1000 + i, joy);
    records.push_back(
        Chunk(24 * kMiB, "zstd", PaddedChunkRecords(m, 24 * kMiB)));
  }
  WriteBytes(bag, Mcap(records));
  const int code = RunBounded(
      [&] {
        auto reader = ros2::OpenMcap(bag);
        std::vector<int64_t> times;
        reader->Visit({"/t"}, [&](const ros2::StorageTopic& t, int64_t time,
                                  const uint8_t* data, size_t size) {
          if (t.name == "/t" && Bytes(data, data + size) == joy)
            times.push_back(time);
        });
        return times == std::vector<int64_t>{1000, 1001, 1002, 1003, 1004, 1005}
                   ? 0
                   : 1;
      },
      96 * kMiB, 60);
  EXPECT_EQ(code, 0);
}

TEST(McapLimits, InterleavedChunksAreReadInTimeOrderWithinABudget) {
  // Two chunks of 1 MiB whose messages alternate in time: read in time
  // order, each chunk is decompressed again at each switch.
  TempDir dir;
  const fs::path bag = dir.path() / "interleaved.mcap";
  const Bytes joy = ros2::Encode(ros2::JoyMsg(true));
  std::vector<Bytes> records = {Definitions()};
  for (int c = 0; c < 2; ++c) {
    Bytes messages;
    for (int k = 0; k < 3; ++k)
      Append(&messages, MessageRecord(2 * k + c, joy));
    records.push_back(Chunk(kMiB, "zstd", PaddedChunkRecords(messages, kMiB)));
  }
  WriteBytes(bag, Mcap(records));
  auto times = [&](const ros2::McapLimits& limits) {
    std::vector<int64_t> t;
    ros2::OpenMcap(bag, limits)
        ->Visit({"/t"}, [&](const ros2::StorageTopic&, int64_t time,
                            const uint8_t*, size_t) { t.push_back(time); });
    return t;
  };
  ros2::McapLimits limits;
  EXPECT_EQ(times(limits), (std::vector<int64_t>{0, 1, 2, 3, 4, 5}));
  // Six decompressions of 1 MiB: more than 2 MiB + 3 MiB again.
  limits.max_file_bytes = 3 * kMiB;
  EXPECT_EQ(Refuses([&] { times(limits); },
                    {bag.string() + ": the messages of its chunks interleave "
                                    "in time so much"}),
            0);
}

// ---- metadata.yaml
// -----------------------------------------------------------

Plan TestPlan() {
  return PlanForSession(LoadSession(fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" /
                                    "paper-fixed-camera"));
}

std::string ImportError(const fs::path& bag) {
  static const Plan plan = TestPlan();
  try {
    ImportRosbag2(bag, plan);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

// A bag folder with a.mcap (one pose message) and metadata.yaml naming
// files (YAML flow sequence items, as written).
fs::path BagFolder(const fs::path& dir, const std::string& files,
                   const std::string& extra = "") {
  fs::create_directories(dir);
  ros2::McapWriter w("");
  w.Write(w.Channel("/PSM1/measured_cp", ros2::kPoseStamped), 1000,
          ros2::Encode(ros2::PoseStamped{}));
  WriteBytes(dir / "a.mcap", w.Finish());
  WriteText(dir / "metadata.yaml",
            "rosbag2_bagfile_information:\n  version: 5\n" + extra +
                "  relative_file_paths: " + files + "\n");
  return dir;
}

const std::string kField =
    "metadata.yaml: rosbag2_bagfile_information.relative_file_paths: ";

TEST(Rosbag2Metadata, IsATextInputWithItsLimits) {
  TempDir dir;
  std::string aliases = "[&f a.mcap";
  for (int i = 0; i < 700; ++i) aliases += ", *f";
  const fs::path bag = BagFolder(dir.path() / "aliases", aliases + "]");
  const std::string e = ImportError(bag);
  EXPECT_NE(e.find("metadata.yaml: line 3: more than 100 YAML aliases"),
            std::string::npos)
      << e;
  const fs::path long_name =
      BagFolder(dir.path() / "long", "[" + std::string(5000, 'x') + "]");
  EXPECT_NE(ImportError(long_name).find("a value longer than 4096 bytes"),
            std::string::npos);
  std::string many = "[a.mcap";
  for (int i = 0; i < 1000; ++i) many += ", f" + std::to_string(i) + ".mcap";
  const std::string m = ImportError(BagFolder(dir.path() / "many", many + "]"));
  EXPECT_NE(m.find(kField + "names 1001 storage files, more than the limit "
                            "of 1000"),
            std::string::npos)
      << m;
}

TEST(Rosbag2Metadata, EachStorageFileIsNamedOnce) {
  TempDir dir;
  for (const std::string& files : {"[a.mcap, a.mcap]", "[a.mcap, ./a.mcap]",
                                   "[a.mcap, b.mcap]", "[a.mcap, c.mcap]"}) {
    const fs::path bag = dir.path() / "bag";
    fs::remove_all(bag);
    BagFolder(bag, files);
    fs::create_symlink("a.mcap", bag / "b.mcap");
    fs::create_hard_link(bag / "a.mcap", bag / "c.mcap");
    const std::string e = ImportError(bag);
    EXPECT_NE(e.find(kField), std::string::npos) << files << ": " << e;
    EXPECT_NE(e.find("a second time (also through another name or a link)"),
              std::string::npos)
        << files << ": " << e;
  }
}

TEST(Rosbag2Metadata, FilesOutsideTheFolderAreRefused) {
  TempDir dir;
  const fs::path bag = BagFolder(dir.path() / "bag", "[out.mcap]");
  fs::copy_file(bag / "a.mcap", dir.path() / "elsewhere.mcap");
  fs::create_symlink(dir.path() / "elsewhere.mcap", bag / "out.mcap");
  const std::string e = ImportError(bag);
  EXPECT_NE(e.find(kField + "'out.mcap' is not a path inside the bag folder "
                            "(or it links out of it)"),
            std::string::npos)
      << e;
  EXPECT_NE(ImportError(BagFolder(dir.path() / "up", "[../bag/a.mcap]"))
                .find("is not a path inside the bag folder"),
            std::string::npos);
}

TEST(Rosbag2Metadata, OneRecordingIsStoredInOneFormat) {
  TempDir dir;
  const fs::path bag = BagFolder(dir.path() / "bag", "[a.db3, a.mcap]");
  auto db3 = ros2::CreateDb3(bag / "a.db3");
  db3->Write("/PSM1/measured_cp", ros2::kPoseStamped, 1000,
             ros2::Encode(ros2::PoseStamped{}));
  db3->Close();
  db3.reset();
  const std::string e = ImportError(bag);
  EXPECT_NE(e.find(kField + "names files of two storages, sqlite3 (a.db3) "
                            "and mcap (a.mcap): a bag is stored in one "
                            "format"),
            std::string::npos)
      << e;
  const fs::path id = BagFolder(dir.path() / "id", "[a.mcap]",
                                "  storage_identifier: sqlite3\n");
  const std::string f = ImportError(id);
  EXPECT_NE(f.find("metadata.yaml: rosbag2_bagfile_information."
                   "storage_identifier: is sqlite3, but a.mcap is stored as "
                   "mcap"),
            std::string::npos)
      << f;
}

// ---- .db3
// --------------------------------------------------------------------

void Sql(const fs::path& file, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
  EXPECT_EQ(rc, SQLITE_OK) << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(db);
}

fs::path PoseDb3(const fs::path& file, int64_t time) {
  auto w = ros2::CreateDb3(file);
  w->Write("/PSM1/measured_cp", ros2::kPoseStamped, time,
           ros2::Encode(ros2::PoseStamped{}));
  w->Close();
  return file;
}

TEST(Db3Hardening, AWalModeFileIsReadWithoutWritingBesideIt) {
  TempDir dir;
  const fs::path db3 = PoseDb3(dir.path() / "wal.db3", 1000);
  Sql(db3, "PRAGMA journal_mode=WAL;");
  ASSERT_FALSE(fs::exists(dir.path() / "wal.db3-wal"));
  {
    auto r = ros2::OpenDb3(db3);
    ASSERT_EQ(r->Topics().size(), 1u);
    int n = 0;
    r->Visit({"/PSM1/measured_cp"},
             [&](const ros2::StorageTopic&, int64_t t, const uint8_t*, size_t) {
               n += t == 1000;
             });
    EXPECT_EQ(n, 1);
  }
  for (const auto& e : fs::directory_iterator(dir.path()))
    EXPECT_EQ(e.path().filename(), "wal.db3") << "written beside the input";
  // A log that holds changes is not silently left out.
  WriteText(dir.path() / "wal.db3-wal", "changes");
  EXPECT_EQ(Refuses([&] { ros2::OpenDb3(db3); },
                    {db3.string() + ": has a write-ahead log (wal.db3-wal)"}),
            0);
}

TEST(Db3Hardening, MessagesMustBeATable) {
  TempDir dir;
  const fs::path db3 = dir.path() / "view.db3";
  Sql(db3,
      "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, "
      "serialization_format TEXT, offered_qos_profiles TEXT);"
      "INSERT INTO topics VALUES (1, '/t', 'sensor_msgs/msg/Joy', 'cdr', '');"
      "CREATE VIEW messages AS WITH RECURSIVE r(id, topic_id, timestamp, "
      "data) AS (SELECT 1, 1, 0, x'' UNION ALL SELECT id + 1, 1, "
      "timestamp + 1, data FROM r LIMIT 1000) SELECT * FROM r;");
  EXPECT_EQ(Refuses([&] { ros2::OpenDb3(db3); },
                    {db3.string() + ": messages: is a view, not a table"}),
            0);
}

TEST(Db3Hardening, ATimestampBefore1970IsRefused) {
  TempDir dir;
  const fs::path db3 =
      PoseDb3(dir.path() / "min.db3", std::numeric_limits<int64_t>::min());
  EXPECT_EQ(Refuses(
                [&] {
                  ros2::OpenDb3(db3)->Visit(
                      {"/PSM1/measured_cp"},
                      [](const ros2::StorageTopic&, int64_t, const uint8_t*,
                         size_t) {});
                },
                {db3.string() + ": /PSM1/measured_cp: a message's timestamp "
                                "is -9223372036854775808 ns, before 1970"}),
            0);
}

}  // namespace
}  // namespace touchcal
