// The recorder's HDF5 dataset writer: every row and field read back with the plain HDF5 C API and with h5py, the
// metadata attributes, the no-overwrite rule, errors with HDF5's text and no stderr spam, and a crash after flush().
#include <fcntl.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "dataset_writer.hpp"

namespace helisim::recorder {
namespace {

namespace fs = std::filesystem;

// The two record types. Both have padding, which the file must not contain. Keep the values in sync with
// read_with_h5py.py.
struct RangeRecord {  // "ranges": schema by HELISIM_SCHEMA_FIELD
  double t;
  std::uint64_t seq;
  double range[8];
  std::uint8_t valid;
  std::int32_t status;
};

struct StateRecord {  // "state": schema by TableSchema::add
  double t;
  std::array<double, 4> q;
  std::int64_t frame;
  std::uint32_t flags;
  std::uint64_t stamp_ns;
  std::uint8_t mode;
};

constexpr std::size_t kRows = 10000;

RangeRecord range_row(std::size_t i) {
  RangeRecord r{};
  r.t = static_cast<double>(i) * 0.01;
  r.seq = 0xFFFFFFFF00000000ULL + i;  // above INT64_MAX and 2^53
  for (int k = 0; k < 8; ++k) r.range[k] = static_cast<double>(i) + k * 0.125;
  r.valid = static_cast<std::uint8_t>((i * 7) % 256);
  r.status = 7 - 3 * static_cast<std::int32_t>(i);
  return r;
}

StateRecord state_row(std::size_t i) {
  StateRecord s{};
  s.t = static_cast<double>(i) * 0.01;
  for (int k = 0; k < 4; ++k) s.q[k] = static_cast<double>(i % 97) * 0.5 - k * 0.25;
  s.frame = (static_cast<std::int64_t>(i) - 5000) * 1000000007LL;
  s.flags = 0xF0000000u | static_cast<std::uint32_t>(i);
  s.stamp_ns = 1700000000000000000ULL + i * 10000000ULL;
  s.mode = static_cast<std::uint8_t>(i % 5);
  return s;
}

TableSchema range_schema() {
  TableSchema s;
  HELISIM_SCHEMA_FIELD(s, RangeRecord, t);
  HELISIM_SCHEMA_FIELD(s, RangeRecord, seq);
  HELISIM_SCHEMA_FIELD(s, RangeRecord, range);
  HELISIM_SCHEMA_FIELD(s, RangeRecord, valid);
  HELISIM_SCHEMA_FIELD(s, RangeRecord, status);
  return s;
}

TableSchema state_schema() {
  TableSchema s;
  s.add("t", offsetof(StateRecord, t), FieldType::Float64)
      .add("q", offsetof(StateRecord, q), FieldType::Float64, 4)
      .add("frame", offsetof(StateRecord, frame), FieldType::Int64)
      .add("flags", offsetof(StateRecord, flags), FieldType::UInt32)
      .add("stamp_ns", offsetof(StateRecord, stamp_ns), FieldType::UInt64)
      .add("mode", offsetof(StateRecord, mode), FieldType::UInt8);
  return s;
}

std::string big_text() {
  std::string s;
  for (int i = 0; s.size() < 100000; ++i) s += "KEY_" + std::to_string(i) + " = " + std::to_string(i * 0.5) + "\n";
  return s;
}

Metadata sample_metadata() {
  Metadata m;
  m.text = {{"parameters", "base = \"r50\"\nWT = 122.85  # lb\n"},
            {"scenario", "hover, 8-channel ranging \xC2\xB0"},  // UTF-8 degree sign
            {"software_version", "helisim 0.1.0"},
            {"empty", ""},
            {"big_text", big_text()}};  // over HDF5's 64 KiB object-header limit for a fixed-length attribute
  m.numbers = {{"seed", 42.0}, {"rate_hz", 100.0}, {"pi", 3.141592653589793}};
  return m;
}

// --- Reading back with the HDF5 C API only -------------------------------------------------------------------------

struct H5 {  // closes any HDF5 id
  hid_t id;
  explicit H5(hid_t i) : id(i) {}
  ~H5() {
    if (id >= 0) H5Idec_ref(id);
  }
  H5(const H5&) = delete;
  H5& operator=(const H5&) = delete;
};

hid_t array_of(hid_t base, hsize_t n) { return H5Tarray_create2(base, 1, &n); }

hid_t range_memory_type() {
  const hid_t t = H5Tcreate(H5T_COMPOUND, sizeof(RangeRecord));
  H5 ranges(array_of(H5T_NATIVE_DOUBLE, 8));
  H5Tinsert(t, "t", offsetof(RangeRecord, t), H5T_NATIVE_DOUBLE);
  H5Tinsert(t, "seq", offsetof(RangeRecord, seq), H5T_NATIVE_UINT64);
  H5Tinsert(t, "range", offsetof(RangeRecord, range), ranges.id);
  H5Tinsert(t, "valid", offsetof(RangeRecord, valid), H5T_NATIVE_UINT8);
  H5Tinsert(t, "status", offsetof(RangeRecord, status), H5T_NATIVE_INT32);
  return t;
}

hid_t state_memory_type() {
  const hid_t t = H5Tcreate(H5T_COMPOUND, sizeof(StateRecord));
  H5 q(array_of(H5T_NATIVE_DOUBLE, 4));
  H5Tinsert(t, "t", offsetof(StateRecord, t), H5T_NATIVE_DOUBLE);
  H5Tinsert(t, "q", offsetof(StateRecord, q), q.id);
  H5Tinsert(t, "frame", offsetof(StateRecord, frame), H5T_NATIVE_INT64);
  H5Tinsert(t, "flags", offsetof(StateRecord, flags), H5T_NATIVE_UINT32);
  H5Tinsert(t, "stamp_ns", offsetof(StateRecord, stamp_ns), H5T_NATIVE_UINT64);
  H5Tinsert(t, "mode", offsetof(StateRecord, mode), H5T_NATIVE_UINT8);
  return t;
}

template <class Record>
std::vector<Record> read_table(hid_t file, const char* name, hid_t memory_type) {
  H5 dataset(H5Dopen2(file, name, H5P_DEFAULT));
  EXPECT_GE(dataset.id, 0) << name;
  if (dataset.id < 0) return {};
  H5 space(H5Dget_space(dataset.id));
  EXPECT_EQ(H5Sget_simple_extent_ndims(space.id), 1);
  hsize_t dims[1] = {0};
  hsize_t max_dims[1] = {0};
  H5Sget_simple_extent_dims(space.id, dims, max_dims);
  EXPECT_EQ(max_dims[0], H5S_UNLIMITED) << name;
  std::vector<Record> rows(dims[0]);
  if (!rows.empty()) {
    EXPECT_GE(H5Dread(dataset.id, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data()), 0);
  }
  return rows;
}

::testing::AssertionResult ranges_match(const std::vector<RangeRecord>& rows, std::size_t expected_rows) {
  if (rows.size() != expected_rows) return ::testing::AssertionFailure() << rows.size() << " rows, not " << expected_rows;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const RangeRecord e = range_row(i);
    const RangeRecord& r = rows[i];
    bool ok = r.t == e.t && r.seq == e.seq && r.valid == e.valid && r.status == e.status;
    for (int k = 0; k < 8; ++k) ok = ok && r.range[k] == e.range[k];
    if (!ok) {
      return ::testing::AssertionFailure() << "ranges row " << i << ": t " << r.t << " seq " << r.seq << " range[7] "
                                           << r.range[7] << " valid " << int(r.valid) << " status " << r.status;
    }
  }
  return ::testing::AssertionSuccess();
}

::testing::AssertionResult states_match(const std::vector<StateRecord>& rows, std::size_t expected_rows) {
  if (rows.size() != expected_rows) return ::testing::AssertionFailure() << rows.size() << " rows, not " << expected_rows;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const StateRecord e = state_row(i);
    const StateRecord& s = rows[i];
    if (!(s.t == e.t && s.q == e.q && s.frame == e.frame && s.flags == e.flags && s.stamp_ns == e.stamp_ns &&
          s.mode == e.mode)) {
      return ::testing::AssertionFailure() << "state row " << i << ": t " << s.t << " q[3] " << s.q[3] << " frame "
                                           << s.frame << " flags " << s.flags << " stamp " << s.stamp_ns << " mode "
                                           << int(s.mode);
    }
  }
  return ::testing::AssertionSuccess();
}

std::string read_string_attribute(hid_t object, const char* name) {
  H5 attr(H5Aopen(object, name, H5P_DEFAULT));
  if (attr.id < 0) return "<missing>";
  H5 type(H5Aget_type(attr.id));
  if (H5Tget_class(type.id) != H5T_STRING || H5Tis_variable_str(type.id) <= 0) return "<not a variable-length string>";
  if (H5Tget_cset(type.id) != H5T_CSET_UTF8) return "<not UTF-8>";
  H5 memory_type(H5Tcopy(H5T_C_S1));
  H5Tset_size(memory_type.id, H5T_VARIABLE);
  H5Tset_cset(memory_type.id, H5T_CSET_UTF8);
  char* value = nullptr;
  if (H5Aread(attr.id, memory_type.id, &value) < 0) return "<unreadable>";
  std::string s = value ? value : "";
  H5free_memory(value);
  return s;
}

double read_number_attribute(hid_t object, const char* name) {
  H5 attr(H5Aopen(object, name, H5P_DEFAULT));
  double value = std::nan("");
  if (attr.id >= 0) H5Aread(attr.id, H5T_NATIVE_DOUBLE, &value);
  return value;
}

// --- Fixture: a fresh temporary directory per test, kept (and named) when the test fails or when the environment
// has HELISIM_KEEP_TEST_FILES set -----------------------------------------------------------------------------------

class DatasetWriterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "helisim_dataset_writer_XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override {
    if (HasFailure() || std::getenv("HELISIM_KEEP_TEST_FILES") != nullptr) {
      std::cout << "files kept in " << dir_ << "\n";
    } else {
      std::error_code ec;
      fs::remove_all(dir_, ec);
    }
  }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }

  /// The sample: both tables, kRows each, appended in uneven batches with a flush in the middle.
  void write_sample(const std::string& path) {
    DatasetWriter w = DatasetWriter::create(path, sample_metadata());
    const TableHandle ranges = w.add_table("ranges", range_schema(), sizeof(RangeRecord));
    const TableHandle state = w.add_table("state", state_schema(), sizeof(StateRecord), TableOptions{1024, 1});
    std::vector<StateRecord> states(kRows);
    for (std::size_t i = 0; i < kRows; ++i) states[i] = state_row(i);
    const std::size_t batches[] = {1, 7, 1500, 3, 1024, 2048, 1, 900};
    std::size_t next_state = 0;
    for (std::size_t i = 0; i < kRows; ++i) {
      w.append_record(ranges, range_row(i));
      if (i == 3333) w.flush();  // a partial chunk in both tables
      if (i % 500 == 0 && next_state < kRows) {
        const std::size_t n = std::min(batches[(i / 500) % 8], kRows - next_state);
        w.append(state, &states[next_state], n);
        next_state += n;
      }
    }
    w.append(state, &states[next_state], kRows - next_state);
    EXPECT_EQ(w.rows(ranges), kRows);
    EXPECT_EQ(w.rows(state), kRows);
    w.flush();
    w.close();
  }

  fs::path dir_;
};

bool h5py_available() { return std::system("/usr/bin/python3 -c 'import h5py' >/dev/null 2>&1") == 0; }

std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string h5py_script() {
  if (const char* env = std::getenv("HELISIM_READ_WITH_H5PY")) return env;
  return (fs::absolute(fs::path(__FILE__)).parent_path() / "read_with_h5py.py").string();
}

/// Runs read_with_h5py.py on `path`; returns its exit status.
int run_h5py_check(const std::string& path, const std::string& extra_args = "") {
  const std::string command = "/usr/bin/python3 " + quoted(h5py_script()) + " " + quoted(path) + " " + extra_args;
  std::cout << "running: " << command << std::endl;
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

// --- Tests ---------------------------------------------------------------------------------------------------------

TEST_F(DatasetWriterTest, EveryRowAndFieldReadsBackWithTheHdf5CApi) {
  const std::string path = file("run.h5");
  ::testing::internal::CaptureStderr();
  write_sample(path);
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");

  H5 f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  ASSERT_GE(f.id, 0);
  {
    H5 type(range_memory_type());
    EXPECT_TRUE(ranges_match(read_table<RangeRecord>(f.id, "ranges", type.id), kRows));
  }
  {
    H5 type(state_memory_type());
    EXPECT_TRUE(states_match(read_table<StateRecord>(f.id, "state", type.id), kRows));
  }
}

TEST_F(DatasetWriterTest, TablesArePlainPackedCompoundDatasetsChunkedAndCompressed) {
  const std::string path = file("run.h5");
  write_sample(path);
  H5 f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  ASSERT_GE(f.id, 0);
  H5 d(H5Dopen2(f.id, "ranges", H5P_DEFAULT));
  ASSERT_GE(d.id, 0);
  H5 type(H5Dget_type(d.id));
  ASSERT_EQ(H5Tget_class(type.id), H5T_COMPOUND);
  ASSERT_EQ(H5Tget_nmembers(type.id), 5);
  EXPECT_EQ(H5Tget_size(type.id), 8u + 8u + 64u + 1u + 4u);  // packed: no padding in the file
  const char* names[] = {"t", "seq", "range", "valid", "status"};
  const H5T_class_t classes[] = {H5T_FLOAT, H5T_INTEGER, H5T_ARRAY, H5T_INTEGER, H5T_INTEGER};
  for (unsigned i = 0; i < 5; ++i) {
    char* name = H5Tget_member_name(type.id, i);
    EXPECT_STREQ(name, names[i]);
    H5free_memory(name);
    EXPECT_EQ(H5Tget_member_class(type.id, i), classes[i]) << names[i];
  }
  H5 range_type(H5Tget_member_type(type.id, 2));
  ASSERT_EQ(H5Tget_array_ndims(range_type.id), 1);
  hsize_t n = 0;
  H5Tget_array_dims2(range_type.id, &n);
  EXPECT_EQ(n, 8u);
  H5 seq_type(H5Tget_member_type(type.id, 1));
  EXPECT_EQ(H5Tget_sign(seq_type.id), H5T_SGN_NONE);
  EXPECT_EQ(H5Tget_order(seq_type.id), H5T_ORDER_LE);

  H5 dcpl(H5Dget_create_plist(d.id));
  EXPECT_EQ(H5Pget_layout(dcpl.id), H5D_CHUNKED);
  hsize_t chunk = 0;
  EXPECT_EQ(H5Pget_chunk(dcpl.id, 1, &chunk), 1);
  EXPECT_EQ(chunk, 1024u);
  if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0) {
    EXPECT_EQ(H5Pget_nfilters(dcpl.id), 2);
    unsigned flags = 0;
    size_t nelmts = 0;
    EXPECT_EQ(H5Pget_filter_by_id2(dcpl.id, H5Z_FILTER_SHUFFLE, &flags, &nelmts, nullptr, 0, nullptr, nullptr), 0);
    unsigned level = 0;
    nelmts = 1;
    EXPECT_EQ(H5Pget_filter_by_id2(dcpl.id, H5Z_FILTER_DEFLATE, &flags, &nelmts, &level, 0, nullptr, nullptr), 0);
    EXPECT_EQ(level, 1u);
  }
}

TEST_F(DatasetWriterTest, MetadataIsStringAndNumberAttributesOfTheRootGroup) {
  const std::string path = file("run.h5");
  write_sample(path);
  H5 f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  ASSERT_GE(f.id, 0);
  H5 root(H5Gopen2(f.id, "/", H5P_DEFAULT));
  const Metadata m = sample_metadata();
  H5O_info_t info;
  ASSERT_GE(H5Oget_info2(root.id, &info, H5O_INFO_NUM_ATTRS), 0);
  EXPECT_EQ(info.num_attrs, m.text.size() + m.numbers.size());
  for (const auto& [name, value] : m.text) EXPECT_EQ(read_string_attribute(root.id, name.c_str()), value) << name;
  for (const auto& [name, value] : m.numbers) EXPECT_EQ(read_number_attribute(root.id, name.c_str()), value) << name;
}

TEST_F(DatasetWriterTest, H5pyReadsTheColumnsWithNoHelisimCode) {
  const std::string path = file("run.h5");
  write_sample(path);
  if (!h5py_available()) GTEST_SKIP() << "/usr/bin/python3 cannot import h5py (apt-get install python3-h5py)";
  ASSERT_TRUE(fs::exists(h5py_script())) << h5py_script() << " (set HELISIM_READ_WITH_H5PY)";
  std::cout << "h5py check of " << path << std::endl;
  EXPECT_EQ(run_h5py_check(path), 0);
}

TEST_F(DatasetWriterTest, NeverOverwritesAFile) {
  const std::string path = file("run.h5");
  {
    DatasetWriter w = DatasetWriter::create(path, {{{"scenario", "first"}}, {}});
    w.close();
  }
  const auto size = fs::file_size(path);
  ::testing::internal::CaptureStderr();
  try {
    DatasetWriter::create(path, {{{"scenario", "second"}}, {}});
    ADD_FAILURE() << "create() overwrote " << path;
  } catch (const FileExistsError& e) {
    EXPECT_EQ(e.path(), path);
    EXPECT_NE(std::string(e.what()).find("exists"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
  EXPECT_EQ(fs::file_size(path), size);
  {
    H5 f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    EXPECT_EQ(read_string_attribute(f.id, "scenario"), "first");
  }

  // Nor a file that is not HDF5, nor through a dangling symlink.
  const std::string notes = file("notes.h5");
  std::ofstream(notes) << "not HDF5\n";
  EXPECT_THROW(DatasetWriter::create(notes), FileExistsError);
  std::ifstream in(notes);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "not HDF5");
  const std::string link = file("link.h5");
  fs::create_symlink(file("target.h5"), link);
  EXPECT_THROW(DatasetWriter::create(link), FileExistsError);
  EXPECT_FALSE(fs::exists(file("target.h5")));
}

TEST_F(DatasetWriterTest, NextFreePathInsertsANumberBeforeTheExtension) {
  const std::string run = file("run.h5");
  EXPECT_EQ(next_free_path(run), run);
  std::ofstream(run).put('x');
  EXPECT_EQ(next_free_path(run), file("run.1.h5"));
  std::ofstream(file("run.1.h5")).put('x');
  std::ofstream(file("run.3.h5")).put('x');
  EXPECT_EQ(next_free_path(run), file("run.2.h5"));
  std::ofstream(file("run.2.h5")).put('x');
  EXPECT_EQ(next_free_path(run), file("run.4.h5"));

  fs::create_directory(dir_ / "a.d");
  const std::string bare = (dir_ / "a.d" / "log").string();
  std::ofstream(bare).put('x');
  EXPECT_EQ(next_free_path(bare), (dir_ / "a.d" / "log.1").string());
  fs::create_symlink(dir_ / "missing", dir_ / "a.d" / "log.1");  // dangling: taken
  EXPECT_EQ(next_free_path(bare), (dir_ / "a.d" / "log.2").string());

  // The loop the recorder runs: a new file every time.
  for (int i = 0; i < 3; ++i) DatasetWriter::create(next_free_path(file("loop.h5"))).close();
  EXPECT_TRUE(fs::exists(file("loop.h5")));
  EXPECT_TRUE(fs::exists(file("loop.1.h5")));
  EXPECT_TRUE(fs::exists(file("loop.2.h5")));
}

TEST_F(DatasetWriterTest, ErrorsCarryHdf5TextAndPrintNothing) {
  H5E_auto2_t before_func = nullptr;
  void* before_data = nullptr;
  H5Eget_auto2(H5E_DEFAULT, &before_func, &before_data);
  ::testing::internal::CaptureStderr();

  // HDF5's own failure: its error text in the exception.
  try {
    DatasetWriter::create(file("no/such/dir/run.h5"));
    ADD_FAILURE() << "created a file in a missing directory";
  } catch (const FileExistsError& e) {
    ADD_FAILURE() << e.what();
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no/such/dir/run.h5"), std::string::npos) << e.what();
  }
  EXPECT_THROW(DatasetWriter::create(file("dup.h5"), {{{"a", "1"}}, {{"a", 2.0}}}), DatasetError);
  EXPECT_FALSE(fs::exists(file("dup.h5")));
  EXPECT_THROW(DatasetWriter::create(file("nul.h5"), {{{"a", std::string("x\0y", 3)}}, {}}), DatasetError);
  EXPECT_FALSE(fs::exists(file("nul.h5")));

  DatasetWriter w = DatasetWriter::create(file("run.h5"));
  const TableHandle ranges = w.add_table("ranges", range_schema(), sizeof(RangeRecord));
  EXPECT_THROW(w.add_table("ranges", range_schema(), sizeof(RangeRecord)), DatasetError);
  EXPECT_THROW(w.add_table("a/b", range_schema(), sizeof(RangeRecord)), DatasetError);
  EXPECT_THROW(w.add_table("empty", TableSchema{}, 8), DatasetError);
  EXPECT_THROW(w.add_table("short", range_schema(), sizeof(RangeRecord) - 8), DatasetError);
  TableSchema overlapping;
  overlapping.add("a", 0, FieldType::Float64, 2).add("b", 8, FieldType::Int32);
  EXPECT_THROW(w.add_table("overlap", overlapping, 16), DatasetError);
  EXPECT_THROW(TableSchema{}.add("x", 0, FieldType::UInt8).add("x", 1, FieldType::UInt8), DatasetError);
  EXPECT_THROW(TableSchema{}.add("x", 0, FieldType::UInt8, 0), DatasetError);

  DatasetWriter other = DatasetWriter::create(file("other.h5"));
  const TableHandle foreign = other.add_table("state", state_schema(), sizeof(StateRecord));
  const StateRecord s = state_row(0);
  EXPECT_THROW(w.append(foreign, &s, 1), DatasetError);
  EXPECT_THROW(w.append_record(ranges, s), DatasetError);  // wrong record type

  // The writer is still fine after all of these.
  w.append_record(ranges, range_row(0));
  w.close();
  w.close();
  EXPECT_THROW(w.append_record(ranges, range_row(1)), DatasetError);
  EXPECT_THROW(w.flush(), DatasetError);

  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
  H5E_auto2_t after_func = nullptr;
  void* after_data = nullptr;
  H5Eget_auto2(H5E_DEFAULT, &after_func, &after_data);
  EXPECT_EQ(after_func, before_func) << "the caller's HDF5 error printing is restored";
  EXPECT_EQ(after_data, before_data);
  H5 f(H5Fopen(file("run.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  H5 type(range_memory_type());
  EXPECT_TRUE(ranges_match(read_table<RangeRecord>(f.id, "ranges", type.id), 1));
}

TEST_F(DatasetWriterTest, MovedWriterKeepsItsTables) {
  DatasetWriter a = DatasetWriter::create(file("run.h5"));
  const TableHandle state = a.add_table("state", state_schema(), sizeof(StateRecord), TableOptions{16, 0});
  for (std::size_t i = 0; i < 40; ++i) a.append_record(state, state_row(i));
  DatasetWriter b = std::move(a);
  EXPECT_FALSE(a.is_open());  // NOLINT(bugprone-use-after-move): moved-from is closed, by contract
  EXPECT_THROW(a.append_record(state, state_row(40)), DatasetError);
  for (std::size_t i = 40; i < 50; ++i) b.append_record(state, state_row(i));
  b.close();
  H5 f(H5Fopen(file("run.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  H5 type(state_memory_type());
  EXPECT_TRUE(states_match(read_table<StateRecord>(f.id, "state", type.id), 50));
}

// Arrays of any field type, enums as their underlying type, bool as uint8 (the recorder's ranging "valid" flags).
enum class Source : std::uint32_t { Pilot = 1, Controller = 0xFFFFFFFF };
struct FlagsRecord {
  std::uint8_t valid[8];
  Source source;
  bool stopping;
  std::array<std::int32_t, 3> counts;
};

TEST_F(DatasetWriterTest, IntegerArraysEnumsAndBools) {
  TableSchema schema;
  HELISIM_SCHEMA_FIELD(schema, FlagsRecord, valid);
  HELISIM_SCHEMA_FIELD(schema, FlagsRecord, source);
  HELISIM_SCHEMA_FIELD(schema, FlagsRecord, stopping);
  HELISIM_SCHEMA_FIELD(schema, FlagsRecord, counts);
  ASSERT_EQ(schema.fields().size(), 4u);
  EXPECT_EQ(schema.fields()[0].type, FieldType::UInt8);
  EXPECT_EQ(schema.fields()[0].count, 8u);
  EXPECT_EQ(schema.fields()[1].type, FieldType::UInt32);
  EXPECT_EQ(schema.fields()[2].type, FieldType::UInt8);
  EXPECT_EQ(schema.fields()[3].type, FieldType::Int32);
  EXPECT_EQ(schema.fields()[3].count, 3u);
  auto row = [](std::size_t i) {
    FlagsRecord r{};
    for (std::size_t k = 0; k < 8; ++k) r.valid[k] = static_cast<std::uint8_t>((i >> k) & 1u);
    r.source = i % 2 ? Source::Controller : Source::Pilot;
    r.stopping = i % 3 == 0;
    r.counts = {static_cast<std::int32_t>(i), -static_cast<std::int32_t>(i), 7};
    return r;
  };
  DatasetWriter w = DatasetWriter::create(file("flags.h5"));
  const TableHandle flags = w.add_table("flags", schema, sizeof(FlagsRecord), TableOptions{64, 1});
  for (std::size_t i = 0; i < 300; ++i) w.append_record(flags, row(i));
  w.close();

  H5 f(H5Fopen(file("flags.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  ASSERT_GE(f.id, 0);
  H5 type(H5Tcreate(H5T_COMPOUND, sizeof(FlagsRecord)));
  H5 valid(array_of(H5T_NATIVE_UINT8, 8));
  H5 counts(array_of(H5T_NATIVE_INT32, 3));
  H5Tinsert(type.id, "valid", offsetof(FlagsRecord, valid), valid.id);
  H5Tinsert(type.id, "source", offsetof(FlagsRecord, source), H5T_NATIVE_UINT32);
  H5Tinsert(type.id, "stopping", offsetof(FlagsRecord, stopping), H5T_NATIVE_UINT8);
  H5Tinsert(type.id, "counts", offsetof(FlagsRecord, counts), counts.id);
  const auto rows = read_table<FlagsRecord>(f.id, "flags", type.id);
  ASSERT_EQ(rows.size(), 300u);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const FlagsRecord e = row(i);
    ASSERT_EQ(std::memcmp(rows[i].valid, e.valid, 8), 0) << i;
    ASSERT_EQ(rows[i].source, e.source) << i;
    ASSERT_EQ(rows[i].stopping, e.stopping) << i;
    ASSERT_EQ(rows[i].counts, e.counts) << i;
  }
}

// A write error (the file size limit, RLIMIT_FSIZE) is reported with HDF5's text, and every later write reports it.
// In a child process, so the limit stays there; its stderr goes to a file that must stay empty.
TEST_F(DatasetWriterTest, AWriteErrorIsReportedNotIgnored) {
  const std::string path = file("full.h5");
  const std::string child_stderr = file("child_stderr.txt");
  int pipe_fd[2];
  ASSERT_EQ(pipe(pipe_fd), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(pipe_fd[0]);
    const int err = open(child_stderr.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(err, 2);
    signal(SIGXFSZ, SIG_IGN);
    int code = 0;
    std::string message;
    try {
      DatasetWriter w = DatasetWriter::create(path);
      const TableHandle state = w.add_table("state", state_schema(), sizeof(StateRecord), TableOptions{1024, 0});
      rlimit limit{};
      getrlimit(RLIMIT_FSIZE, &limit);
      limit.rlim_cur = 256 * 1024;
      setrlimit(RLIMIT_FSIZE, &limit);
      std::vector<StateRecord> rows(1000);
      for (std::size_t i = 0; i < rows.size(); ++i) rows[i] = state_row(i);
      try {
        for (int block = 0; block < 40; ++block) {
          w.append(state, rows.data(), rows.size());
          w.flush();
        }
        code = 10;  // 2.4 MB went into a 256 KiB limit without an error
      } catch (const DatasetError& e) {
        message = e.what();
      }
      if (code == 0) {
        try {
          w.append(state, rows.data(), 1);
          code = 11;  // the writer accepted rows after a write error
        } catch (const DatasetError& e) {
          if (std::string(e.what()).find("failed earlier") == std::string::npos) code = 12;
        }
      }
      try {
        w.close();
      } catch (const DatasetError&) {
        // closing a file that cannot be written fails too; it must still release everything
      }
      if (code == 0 && w.is_open()) code = 13;
    } catch (const std::exception& e) {
      message = std::string("unexpected: ") + e.what();
      code = 14;
    }
    if (write(pipe_fd[1], message.data(), message.size()) < 0) code = 15;
    _exit(code);
  }
  close(pipe_fd[1]);
  std::string message;
  char buffer[4096];
  for (ssize_t n; (n = read(pipe_fd[0], buffer, sizeof buffer)) > 0;) message.append(buffer, static_cast<size_t>(n));
  close(pipe_fd[0]);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << message;
  EXPECT_NE(message.find("File too large"), std::string::npos) << message;
  EXPECT_NE(message.find("full.h5"), std::string::npos) << message;
  std::ifstream err(child_stderr);
  std::stringstream printed;
  printed << err.rdbuf();
  EXPECT_EQ(printed.str(), "") << "nothing on stderr";
  std::cout << "the write error: " << message.substr(0, 400) << "\n";
}

// flush_complete_chunks() puts the complete chunks in the file (readable while it is open) and keeps the partly
// filled last chunk buffered; flush() then writes that too.
TEST_F(DatasetWriterTest, FlushCompleteChunksWritesWholeChunksAndKeepsThePartialOneBuffered) {
  const std::string path = file("chunks.h5");
  DatasetWriter w = DatasetWriter::create(path, sample_metadata());
  const TableHandle state = w.add_table("state", state_schema(), sizeof(StateRecord), TableOptions{100, 1});
  for (std::size_t i = 0; i < 250; ++i) w.append_record(state, state_row(i));
  w.flush_complete_chunks();
  const auto rows_in_file = [&] {
    // In this process HDF5 shares the writer's open file: the reader must not ask for locking either.
    H5 access(H5Pcreate(H5P_FILE_ACCESS));
    H5Pset_file_locking(access.id, false, true);
    H5 f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, access.id));
    EXPECT_GE(f.id, 0) << "open for reading while written";
    H5 type(state_memory_type());
    return f.id < 0 ? std::vector<StateRecord>{} : read_table<StateRecord>(f.id, "state", type.id);
  };
  EXPECT_TRUE(states_match(rows_in_file(), 200)) << "two complete chunks of 100 rows";
  EXPECT_EQ(w.rows(state), 250u) << "the 50 rows of the third chunk are still buffered, not lost";
  w.flush();
  EXPECT_TRUE(states_match(rows_in_file(), 250)) << "flush() writes the partial chunk";
  w.close();
  EXPECT_TRUE(states_match(rows_in_file(), 250));
}

// A crash right after flush(): the child writes, flushes, lets the parent read the open file (with the C API and
// h5py), buffers a few more rows and _exit()s without closing. Every flushed row is there; the unflushed ones not.
TEST_F(DatasetWriterTest, AFileFlushedButNeverClosedIsReadableWithEveryFlushedRow) {
  const std::string path = file("crash.h5");
  constexpr std::size_t kFlushed = 2500;  // 2 whole chunks and a partial one
  int ready[2];
  int go[2];
  ASSERT_EQ(pipe(ready), 0);
  ASSERT_EQ(pipe(go), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(ready[0]);
    close(go[1]);
    char c = 'E';
    try {
      // Deliberately never closed nor destroyed: _exit() below.
      auto* w = new DatasetWriter(DatasetWriter::create(path, sample_metadata()));
      const TableHandle state = w->add_table("state", state_schema(), sizeof(StateRecord));
      for (std::size_t i = 0; i < kFlushed; i += 100) {
        std::vector<StateRecord> rows;
        for (std::size_t j = i; j < i + 100; ++j) rows.push_back(state_row(j));
        w->append(state, rows.data(), rows.size());
      }
      w->flush();
      c = 'R';
      if (write(ready[1], &c, 1) != 1) _exit(3);
      if (read(go[0], &c, 1) != 1) _exit(4);
      for (std::size_t j = kFlushed; j < kFlushed + 100; ++j) w->append_record(state, state_row(j));  // buffered
      _exit(0);
    } catch (...) {
      if (write(ready[1], &c, 1) != 1) _exit(5);
      _exit(6);
    }
  }
  close(ready[1]);
  close(go[0]);
  char c = 0;
  const bool child_ready = read(ready[0], &c, 1) == 1 && c == 'R';
  EXPECT_TRUE(child_ready) << "the child failed before flush()";
  if (child_ready) {
    // A reader while the writer is still open.
    {
      H5 f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
      EXPECT_GE(f.id, 0) << "open for reading while written";
      if (f.id >= 0) {
        H5 type(state_memory_type());
        EXPECT_TRUE(states_match(read_table<StateRecord>(f.id, "state", type.id), kFlushed)) << "while open";
      }
    }
    if (h5py_available()) {
      EXPECT_EQ(run_h5py_check(path, "--expect-rows state=2500"), 0) << "h5py while open";
    }
  }
  c = 'G';
  EXPECT_EQ(write(go[1], &c, 1), 1);
  close(go[1]);
  close(ready[0]);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);

  // After the crash.
  H5 f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  ASSERT_GE(f.id, 0) << "the crashed file does not open";
  H5 type(state_memory_type());
  EXPECT_TRUE(states_match(read_table<StateRecord>(f.id, "state", type.id), kFlushed)) << "after the crash";
  EXPECT_EQ(read_string_attribute(f.id, "software_version"), "helisim 0.1.0");
  if (!h5py_available()) GTEST_SKIP() << "/usr/bin/python3 cannot import h5py: the h5py part is skipped";
  EXPECT_EQ(run_h5py_check(path, "--expect-rows state=2500"), 0) << "h5py after the crash";
}


// Rows that arrived out of frame order (a late-matched writer's history after live samples) are put in order in
// place: every row kept, rows with one key in their arrival order.
TEST_F(DatasetWriterTest, SortRowsOrdersAWholeTableByItsKeyKeepingEveryRow) {
  const std::string path = file("sorted.h5");
  DatasetWriter w = DatasetWriter::create(path, sample_metadata());
  const TableHandle ranges = w.add_table("ranges", range_schema(), sizeof(RangeRecord), TableOptions{100, 1});
  // seq 150..249 first (live), then 0..149 (history), then a second row for seq 7: 251 rows over three chunks.
  std::vector<RangeRecord> arrival;
  for (std::size_t i = 150; i < 250; ++i) arrival.push_back(range_row(i));
  for (std::size_t i = 0; i < 150; ++i) arrival.push_back(range_row(i));
  RangeRecord again = range_row(7);
  again.status = -12345;
  arrival.push_back(again);
  for (const auto& r : arrival) w.append_record(ranges, r);
  w.sort_rows(ranges, offsetof(RangeRecord, seq));
  EXPECT_THROW(w.sort_rows(ranges, sizeof(RangeRecord) - 4), DatasetError) << "a key outside the record";
  w.close();
  H5 f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  ASSERT_GE(f.id, 0);
  H5 type(range_memory_type());
  const auto rows = read_table<RangeRecord>(f.id, "ranges", type.id);
  ASSERT_EQ(rows.size(), 251u);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::size_t expected = i <= 7 ? i : i - 1;  // the second seq-7 row follows the first
    EXPECT_EQ(rows[i].seq, range_row(expected).seq) << "row " << i;
    EXPECT_EQ(rows[i].range[3], range_row(expected).range[3]) << "row " << i;
  }
  EXPECT_EQ(rows[7].status, range_row(7).status) << "stable: the first seq-7 row stays first";
  EXPECT_EQ(rows[8].status, -12345);
}
}  // namespace
}  // namespace helisim::recorder
