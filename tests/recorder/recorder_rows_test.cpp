// The recorder's rows (recorder_rows.hpp) against the IDL as idlc compiled it: every member of every recorded topic
// is a column (but the stamp, whose frame and time are the header, and the run id), of the type and length the IDL
// gives it; fill() copies each member into its column; and rows read back from a file (what a restarted recorder's
// --continue-from does) are the rows written. The summary's runs of frames (recording.hpp): missing frames of a stream,
// and frames noted one by one, each against a hand-made list, with the runs beyond the capacity counted.
#include <dds/ddsc/dds_opcodes.h>
#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "recorder_rows.hpp"
#include "recording.hpp"

namespace helisim::recorder {
namespace {

namespace fs = std::filesystem;

/// A top-level member of an IDL struct, from its topic descriptor's serialization ops.
struct IdlMember {
  std::size_t offset = 0;
  bool nested = false;  ///< a struct (the stamp)
  FieldType type = FieldType::Float64;
  std::size_t count = 1;
  std::size_t element_size = 8;
};

/// The column type the recorder stores an IDL element type as; false for a type it has none for (float, short, a
/// string, a sequence, ...): a member of such a type cannot be recorded without a change to the writer.
bool column_type(std::uint32_t code, std::uint32_t flags, FieldType& type, std::size_t& size) {
  switch (code) {
    case DDS_OP_VAL_8BY:
      if (flags & DDS_OP_FLAG_FP) type = FieldType::Float64;
      else type = (flags & DDS_OP_FLAG_SGN) ? FieldType::Int64 : FieldType::UInt64;
      size = 8;
      return true;
    case DDS_OP_VAL_4BY:
      if (flags & DDS_OP_FLAG_FP) return false;
      type = (flags & DDS_OP_FLAG_SGN) ? FieldType::Int32 : FieldType::UInt32;
      size = 4;
      return true;
    case DDS_OP_VAL_BLN:
      type = FieldType::UInt8, size = 1;
      return true;
    case DDS_OP_VAL_ENU:
      if (DDS_OP_FLAGS_SZ(flags) != 4) return false;
      type = FieldType::UInt32, size = 4;
      return true;
    default:
      return false;
  }
}

/// The top-level members of the descriptor's type, in IDL order. Fails the test on an op it does not know.
std::vector<IdlMember> idl_members(const dds_topic_descriptor_t& d) {
  std::vector<IdlMember> members;
  // m_nops counts instructions (of every type the descriptor has), not words.
  for (std::uint32_t n = 0, i = 0; n < d.m_nops; ++n) {
    const std::uint32_t op = d.m_ops[i];
    if (DDS_OP(op) == DDS_OP_RTS) return members;
    if (DDS_OP(op) == DDS_OP_DLC) {  // an appendable struct's header
      ++i;
      continue;
    }
    if (DDS_OP(op) != DDS_OP_ADR) {
      ADD_FAILURE() << d.m_typename << ": op " << std::hex << op << " at " << std::dec << i << " is not a member";
      return members;
    }
    IdlMember m;
    m.offset = d.m_ops[i + 1];
    const std::uint32_t flags = DDS_OP_FLAGS(op);
    const std::uint32_t type = DDS_OP_TYPE(op);
    if (type == DDS_OP_VAL_EXT) {
      m.nested = true;
      i += ((op & DDS_OP_FLAG_EXT) || (flags & DDS_OP_FLAG_OPT)) ? 4 : 3;  // + the size of an external one
    } else if (type == DDS_OP_VAL_ARR) {
      m.count = d.m_ops[i + 2];
      if (!column_type(DDS_OP_SUBTYPE(op), flags, m.type, m.element_size)) {
        ADD_FAILURE() << d.m_typename << ": the array at byte " << m.offset << " has an element type with no column type";
        return members;
      }
      i += DDS_OP_SUBTYPE(op) == DDS_OP_VAL_ENU ? 4 : 3;
    } else {
      if (!column_type(type, flags, m.type, m.element_size)) {
        ADD_FAILURE() << d.m_typename << ": the member at byte " << m.offset << " has a type with no column type";
        return members;
      }
      i += type == DDS_OP_VAL_ENU ? 3 : 2;
    }
    members.push_back(m);
  }
  ADD_FAILURE() << d.m_typename << ": no RTS";
  return members;
}

/// Where a column comes from: the member of its name in the DDS sample.
struct Source {
  const char* name;
  std::size_t sample_offset;
};

/// Each row's columns as recorder_rows.hpp lists them, and its topic's descriptor.
template <class Row>
struct Topic;
#define HELISIM_SOURCE_(member) Source{#member, offsetof(Sample, member)},
#define HELISIM_TOPIC_(Row, COLUMNS)                                                                       \
  template <>                                                                                              \
  struct Topic<Row> {                                                                                      \
    using Sample = Row::Sample;                                                                            \
    static std::vector<Source> columns() { return {COLUMNS(HELISIM_SOURCE_)}; }                           \
  }
HELISIM_TOPIC_(TruthRow, HELISIM_TRUTH_COLUMNS);
HELISIM_TOPIC_(SensorRow, HELISIM_SENSOR_COLUMNS);
HELISIM_TOPIC_(RangingRow, HELISIM_RANGING_COLUMNS);
HELISIM_TOPIC_(ActuatorRow, HELISIM_ACTUATOR_COLUMNS);
HELISIM_TOPIC_(ClockRow, HELISIM_CLOCK_COLUMNS);
HELISIM_TOPIC_(EnvironmentRow, HELISIM_ENVIRONMENT_COLUMNS);
HELISIM_TOPIC_(DoneRow, HELISIM_DONE_COLUMNS);
HELISIM_TOPIC_(PilotRow, HELISIM_PILOT_COLUMNS);

const dds_topic_descriptor_t& descriptor(const helisim_msg_VehicleTruth*) { return helisim_msg_VehicleTruth_desc; }
const dds_topic_descriptor_t& descriptor(const helisim_msg_SensorSample*) { return helisim_msg_SensorSample_desc; }
const dds_topic_descriptor_t& descriptor(const helisim_msg_Ranging*) { return helisim_msg_Ranging_desc; }
const dds_topic_descriptor_t& descriptor(const helisim_msg_ActuatorCommand*) { return helisim_msg_ActuatorCommand_desc; }
const dds_topic_descriptor_t& descriptor(const helisim_msg_FrameClock*) { return helisim_msg_FrameClock_desc; }
const dds_topic_descriptor_t& descriptor(const helisim_msg_EnvironmentSample*) {
  return helisim_msg_EnvironmentSample_desc;
}
const dds_topic_descriptor_t& descriptor(const helisim_msg_FrameDone*) { return helisim_msg_FrameDone_desc; }
const dds_topic_descriptor_t& descriptor(const helisim_msg_PilotCommand*) { return helisim_msg_PilotCommand_desc; }

template <class Row>
std::vector<IdlMember> members_of() {
  return idl_members(descriptor(static_cast<const typename Row::Sample*>(nullptr)));
}

/// A sample of `Row`'s topic whose every element has its own value (`seed` varies them from sample to sample):
/// floats and integers above 2^53 (a copy through the wrong type changes them), booleans and enums alternating
/// within their valid values.
template <class Row>
typename Row::Sample make_sample(std::uint64_t seed) {
  typename Row::Sample s;
  std::memset(&s, 0, sizeof s);
  s.stamp.frame = 0xFFFF000000000000ULL + seed;
  s.stamp.sim_time_s = 0.01 * static_cast<double>(seed) + 0.125;
  s.stamp.frame_id = helisim_msg_FRAME_NED;
  s.run_id = 77;
  auto* bytes = reinterpret_cast<unsigned char*>(&s);
  std::uint64_t k = seed * 1000;
  for (const IdlMember& m : members_of<Row>()) {
    if (m.nested || m.offset == offsetof(typename Row::Sample, run_id)) continue;
    for (std::size_t j = 0; j < m.count; ++j, ++k) {
      unsigned char* p = bytes + m.offset + j * m.element_size;
      if (m.type == FieldType::Float64) {
        const double v = static_cast<double>(k) + 0.5;
        std::memcpy(p, &v, 8);
      } else if (m.element_size == 8) {
        const std::uint64_t v = 0xFFF0000000000000ULL + k;
        std::memcpy(p, &v, 8);
      } else if (m.element_size == 4) {
        const std::uint32_t v = 1 + k % 2;  // an enum: 1 and 2 are valid for every helisim enum
        std::memcpy(p, &v, 4);
      } else {
        *p = static_cast<unsigned char>((k + 1) % 2);  // a boolean
      }
    }
  }
  return s;
}

/// The element `j` of a column or member of `type` at `p`, as an integer (a float by its bits).
std::uint64_t element(const unsigned char* p, FieldType type, std::size_t j) {
  const std::size_t size = field_type_size(type);
  std::uint64_t v = 0;
  std::memcpy(&v, p + j * size, size);  // little-endian
  return v;
}

template <class Row>
class RecorderRowsTest : public ::testing::Test {};
using Rows = ::testing::Types<TruthRow, SensorRow, RangingRow, ActuatorRow, ClockRow, EnvironmentRow, DoneRow, PilotRow>;
TYPED_TEST_SUITE(RecorderRowsTest, Rows);

TYPED_TEST(RecorderRowsTest, EveryMemberOfTheTopicIsAColumnOfItsIdlTypeAndLength) {
  using Row = TypeParam;
  using Sample = typename Row::Sample;
  const TableSchema schema = Row::schema();
  const std::vector<Field>& fields = schema.fields();
  const std::vector<Source> columns = Topic<Row>::columns();
  ASSERT_EQ(fields.size(), 3 + columns.size());
  EXPECT_EQ(fields[0].name, "frame");
  EXPECT_EQ(fields[0].type, FieldType::UInt64);
  EXPECT_EQ(fields[1].name, "sim_time_s");
  EXPECT_EQ(fields[1].type, FieldType::Float64);
  EXPECT_EQ(fields[2].name, "receive_wall_time_s");
  EXPECT_EQ(fields[2].type, FieldType::Float64);
  const std::vector<IdlMember> members = members_of<Row>();
  std::vector<int> uses(members.size(), 0);
  for (std::size_t c = 0; c < columns.size(); ++c) {
    const Field& f = fields[3 + c];
    EXPECT_EQ(f.name, columns[c].name);
    std::size_t m = 0;
    while (m < members.size() && members[m].offset != columns[c].sample_offset) ++m;
    ASSERT_LT(m, members.size()) << f.name << " is no member of " << Row::kTable << "'s IDL type";
    ++uses[m];
    EXPECT_FALSE(members[m].nested) << f.name;
    EXPECT_EQ(f.type, members[m].type) << f.name;
    EXPECT_EQ(f.count, members[m].count) << f.name;
  }
  for (std::size_t m = 0; m < members.size(); ++m) {
    const bool header = members[m].offset == offsetof(Sample, stamp) || members[m].offset == offsetof(Sample, run_id);
    EXPECT_EQ(uses[m], header ? 0 : 1) << Row::kTable << ": the IDL member at byte " << members[m].offset
                                       << " is in " << uses[m] << " columns (add it to the table's list in "
                                       << "recorder_rows.hpp)";
  }
}

TYPED_TEST(RecorderRowsTest, FillCopiesEveryMemberIntoItsColumn) {
  using Row = TypeParam;
  const TableSchema schema = Row::schema();
  const std::vector<Field>& fields = schema.fields();
  const std::vector<Source> columns = Topic<Row>::columns();
  const std::vector<IdlMember> members = members_of<Row>();
  for (std::uint64_t seed : {1u, 2u}) {
    const auto sample = make_sample<Row>(seed);
    Row row{};
    row.fill(sample, 1.7e9 + 0.25);
    EXPECT_EQ(row.frame, sample.stamp.frame);
    EXPECT_EQ(row.sim_time_s, sample.stamp.sim_time_s);
    EXPECT_EQ(row.receive_wall_time_s, 1.7e9 + 0.25);
    const auto* row_bytes = reinterpret_cast<const unsigned char*>(&row);
    const auto* sample_bytes = reinterpret_cast<const unsigned char*>(&sample);
    for (std::size_t c = 0; c < columns.size() && 3 + c < fields.size(); ++c) {
      const Field& f = fields[3 + c];
      for (const IdlMember& m : members) {
        if (m.offset != columns[c].sample_offset || m.type != f.type || m.count != f.count) continue;
        for (std::size_t j = 0; j < f.count; ++j) {
          EXPECT_EQ(element(row_bytes + f.offset, f.type, j), element(sample_bytes + m.offset, m.type, j))
              << Row::kTable << "." << f.name << "[" << j << "], sample " << seed;
        }
      }
    }
  }
}

TYPED_TEST(RecorderRowsTest, RowsReadBackFromAFileAreTheRowsWritten) {
  using Row = TypeParam;
  std::string dir = (fs::temp_directory_path() / "helisim_recorder_rows_XXXXXX").string();
  ASSERT_NE(mkdtemp(dir.data()), nullptr);
  const std::string path = dir + "/rows.h5";
  const TableSchema schema = Row::schema();
  constexpr std::size_t kRows = 250;  // two whole chunks of 100 and a partial one
  std::vector<Row> written(kRows);
  for (std::size_t i = 0; i < kRows; ++i) written[i].fill(make_sample<Row>(i), 1.7e9 + static_cast<double>(i));
  {
    DatasetWriter w = DatasetWriter::create(path);
    const TableHandle table = w.add_table(Row::kTable, schema, sizeof(Row), {100, 1});
    for (const Row& r : written) w.append_record(table, r);
    w.close();
  }
  const std::vector<Row> read = read_records<Row>(path, Row::kTable, schema);
  ASSERT_EQ(read.size(), kRows);
  for (std::size_t i = 0; i < kRows; ++i) {
    for (const Field& f : schema.fields()) {
      const auto* a = reinterpret_cast<const unsigned char*>(&written[i]) + f.offset;
      const auto* b = reinterpret_cast<const unsigned char*>(&read[i]) + f.offset;
      ASSERT_EQ(std::memcmp(a, b, f.size()), 0) << Row::kTable << " row " << i << " column " << f.name;
    }
  }
  fs::remove_all(dir);
}

using Runs = std::vector<std::pair<long long, long long>>;

TEST(RecordingRuns, MissingFramesOfAStreamAsRuns) {
  Table<SensorRow> table;
  unsigned long long repeated = 0;
  for (unsigned long long f : {0ULL, 1ULL, 4ULL, 5ULL, 9ULL, 12ULL, 13ULL, 14ULL, 20ULL}) table.new_answer(f, repeated);
  unsigned long long left_out = 0;
  EXPECT_EQ(table.missing_runs(22, 16, left_out), (Runs{{2, 3}, {6, 8}, {10, 11}, {15, 19}, {21, 22}}));
  EXPECT_EQ(left_out, 0u);
  EXPECT_EQ(table.missing_frames(22), 14u);  // 2 + 3 + 2 + 5 + 2
  EXPECT_EQ(table.missing_runs(22, 2, left_out), (Runs{{2, 3}, {6, 8}}));
  EXPECT_EQ(left_out, 3u);  // 10-11, 15-19, 21-22
  EXPECT_EQ(table.missing_runs(1, 16, left_out), Runs{});
}

TEST(RecordingRuns, FramesNotedOneByOneAsRuns) {
  FrameRuns<3> runs;
  for (long long f : {1, 2, 3, 5, 7, 8, 10, 11, 13}) runs.note(f);
  EXPECT_EQ(runs.count, 3u);
  EXPECT_EQ(Runs(runs.runs.begin(), runs.runs.begin() + 3), (Runs{{1, 3}, {5, 5}, {7, 8}}));
  EXPECT_EQ(runs.frames, 9u);
  EXPECT_EQ(runs.runs_left_out, 2u);  // 10-11 and 13
}

}  // namespace
}  // namespace helisim::recorder
