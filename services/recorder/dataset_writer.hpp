#pragma once
/// @file dataset_writer.hpp
/// HDF5 datasets for the recorder: one new file per run, string and number attributes on its root group, and one
/// table per topic. A table is an extendible, chunked 1-D dataset of an HDF5 compound type whose fields are the
/// members of a fixed-size C++ record. h5py reads it with no helisim code: `h5py.File(f)["name"][:]` is a numpy
/// structured array with the field names given here.
///
///     struct Range { double t; std::uint64_t seq; double range[8]; };
///     TableSchema schema;
///     HELISIM_SCHEMA_FIELD(schema, Range, t);
///     HELISIM_SCHEMA_FIELD(schema, Range, seq);
///     HELISIM_SCHEMA_FIELD(schema, Range, range);       // float64[8]
///     auto w = DatasetWriter::create(next_free_path("out/run.h5"), {{{"scenario", "hover"}}, {{"seed", 7}}});
///     TableHandle ranges = w.add_table("ranges", schema, sizeof(Range));
///     w.append(ranges, records.data(), records.size());
///     w.flush();   // every row so far is on disk: a reader, or a crash now, sees them all
///     w.close();   // or let the destructor do it (it cannot throw: it prints the error)
///
/// The file is in the HDF5 1.8 format (no SWMR): a process crash right after flush() leaves a readable file with
/// every flushed row; a crash between flushes may lose the rows since the last flush (and, rarely, leave metadata
/// that HDF5 cannot read). flush() does not fsync: it protects against the process dying, not the machine.
///
/// Errors throw DatasetError with HDF5's own error text; HDF5's automatic error printing is off during every call.
/// One DatasetWriter must be used from one thread at a time.

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace helisim::recorder {

/// Any failure: a bad schema or argument, or an HDF5 error (its error stack is in what()).
class DatasetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// create() refused because `path` exists: the writer never overwrites a file. Pick another name (next_free_path()).
class FileExistsError : public DatasetError {
 public:
  explicit FileExistsError(const std::string& path);
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// `path` if nothing exists there (not even a dangling symlink), else the first free one of
/// `stem.1.ext`, `stem.2.ext`, ... ("out/run.h5" -> "out/run.1.h5"; "out/run" -> "out/run.1").
/// Only a hint: the name can be taken before create() runs, so retry on FileExistsError.
std::string next_free_path(const std::string& path);

/// Element type of a field; stored little-endian in the file (numpy `<f8`, `<i8`, `<u8`, `<i4`, `<u4`, `u1`).
enum class FieldType { Float64, Int64, UInt64, Int32, UInt32, UInt8 };

/// Bytes of one element of `type`.
constexpr std::size_t field_type_size(FieldType type) {
  return type == FieldType::UInt8 ? 1 : (type == FieldType::Int32 || type == FieldType::UInt32) ? 4 : 8;
}

/// One member of a record.
struct Field {
  std::string name;         ///< the column name in the file
  std::size_t offset = 0;   ///< byte offset in the C++ record (offsetof)
  FieldType type = FieldType::Float64;
  std::size_t count = 1;    ///< 1: a scalar; N > 1: a fixed-length array type[N] (e.g. 8 ranges, a quaternion)
  std::size_t size() const { return count * field_type_size(type); }
};

namespace detail {
template <class T, class = void>
struct FieldTypeOf {
  static_assert(sizeof(T) == 0, "no HDF5 field type for this member: use double, (u)int64, (u)int32, uint8");
};
template <class T>
struct FieldTypeOf<T, std::enable_if_t<std::is_enum_v<T>>> : FieldTypeOf<std::underlying_type_t<T>> {};
template <>
struct FieldTypeOf<double> {
  static constexpr FieldType value = FieldType::Float64;
};
template <class T>
struct FieldTypeOf<T, std::enable_if_t<std::is_integral_v<T>>> {
  static_assert(sizeof(T) == 8 || sizeof(T) == 4 || (sizeof(T) == 1 && !std::is_signed_v<T>),
                "no HDF5 field type for this integer: use (u)int64, (u)int32, uint8 (or bool)");
  static constexpr FieldType value =
      sizeof(T) == 8 ? (std::is_signed_v<T> ? FieldType::Int64 : FieldType::UInt64)
      : sizeof(T) == 4 ? (std::is_signed_v<T> ? FieldType::Int32 : FieldType::UInt32)
                       : FieldType::UInt8;
};
/// Element type and count of a member type: a scalar, T[N] or std::array<T, N>.
template <class T>
struct MemberInfo {
  static constexpr FieldType type = FieldTypeOf<T>::value;
  static constexpr std::size_t count = 1;
};
template <class T, std::size_t N>
struct MemberInfo<T[N]> {
  static constexpr FieldType type = FieldTypeOf<std::remove_cv_t<T>>::value;
  static constexpr std::size_t count = N;
};
template <class T, std::size_t N>
struct MemberInfo<std::array<T, N>> {
  static constexpr FieldType type = FieldTypeOf<std::remove_cv_t<T>>::value;
  static constexpr std::size_t count = N;
};
}  // namespace detail

/// The fields of a fixed-size record (a trivially copyable, standard-layout struct). Fields keep the order they are
/// added in, which is the column order in the file. The struct's padding is not written.
class TableSchema {
 public:
  /// Adds a scalar (count 1) or an array field. Throws DatasetError for an empty or repeated name or count 0.
  TableSchema& add(std::string name, std::size_t offset, FieldType type, std::size_t count = 1);

  /// Adds a field whose type is deduced from the member type `Member` (scalar, `T[N]` or `std::array<T, N>`).
  /// Usually through HELISIM_SCHEMA_FIELD.
  template <class Member>
  TableSchema& add_member(std::string name, std::size_t offset) {
    using Info = detail::MemberInfo<std::remove_cv_t<Member>>;
    static_assert(sizeof(Member) == Info::count * field_type_size(Info::type),
                  "member is not a packed array of its element type");
    return add(std::move(name), offset, Info::type, Info::count);
  }

  const std::vector<Field>& fields() const { return fields_; }

 private:
  std::vector<Field> fields_;
};

/// Adds member `member` of struct `Struct` to `schema`, named as in C++, with offsetof and the deduced type.
#define HELISIM_SCHEMA_FIELD(schema, Struct, member) \
  (schema).add_member<decltype(Struct::member)>(#member, offsetof(Struct, member))

/// String and number attributes of the file's root group (e.g. parameters as text, scenario, version; seed).
/// Numbers are float64: put integers above 2^53 in `text`.
struct Metadata {
  std::vector<std::pair<std::string, std::string>> text;  ///< UTF-8, any length, no NUL (h5py reads them as str)
  std::vector<std::pair<std::string, double>> numbers;
};

/// How a table is stored.
struct TableOptions {
  std::size_t chunk_rows = 1024;  ///< rows per HDF5 chunk, and per write: rows are buffered up to a chunk boundary
  /// 0-9, with the shuffle filter; 0, or deflate missing from libhdf5: uncompressed. A whole chunk is shuffled and
  /// compressed by libdeflate into the pipeline's own bytes (zlib format) and stored with H5Dwrite_chunk, 1.7x the
  /// speed of libhdf5's zlib; a partial chunk goes through libhdf5 (flush() of a partly filled chunk recompresses
  /// it at every flush, see flush_complete_chunks()). Level 1 gives a file ~2.3x smaller than 0 on the recorder's
  /// tables.
  int gzip_level = 1;
  /// Instead of gzip: LZ4 (HDF5's registered filter 32004, the plugin of Debian's hdf5-filter-plugin, which h5py and
  /// any HDF5 reader load from the plugin directory), with the shuffle filter. About 2.3x the recorder's speed of
  /// gzip 1 for a file ~13 % larger (docs/datasets.md). DatasetError when the plugin is missing.
  bool lz4 = false;
};

/// Whether libhdf5 finds the LZ4 filter plugin (filter 32004) and can encode with it.
bool lz4_available();

/// The storage of `helisim run --compression SPEC`: "0" (uncompressed), "1" to "9" (gzip level), "lz4". Returns
/// false for anything else; `chunk_rows` is left as it is.
bool parse_compression(const std::string& spec, TableOptions& options);

/// Options for the file.
struct WriterOptions {
  /// When true (the default), the writer does not take HDF5's lock on the file, so another process can open it
  /// read-only while it is being written (a plot, a check). Such a reader sees the file as of the last flush() if it
  /// opens it after that flush and before the next one; it is not SWMR. When false, HDF5 locks the file and readers
  /// fail with "unable to lock file" until close().
  bool allow_readers_while_open = true;
};

/// A table of a DatasetWriter; valid for that writer only.
struct TableHandle {
  std::uint32_t writer_id = 0;
  std::uint32_t index = 0;
};

/// Writes one new HDF5 file. Move-only; closes (and flushes) on destruction.
class DatasetWriter {
 public:
  /// Creates `path`, which must not exist (FileExistsError if it does; never overwrites, even if the path is taken
  /// between the check and the creation), and writes `metadata` as attributes of "/".
  /// Throws DatasetError (repeated or empty attribute name, missing directory, ...).
  static DatasetWriter create(const std::string& path, const Metadata& metadata = {},
                              const WriterOptions& options = {});

  DatasetWriter(DatasetWriter&& other) noexcept;
  DatasetWriter& operator=(DatasetWriter&& other);  ///< closes this writer's file first (may throw)
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;
  /// close(); an error there is printed to stderr (a destructor cannot throw): call close() to get it.
  ~DatasetWriter();

  /// Creates the empty table `/name` (name without '/') of records of `record_size` bytes laid out as `schema`:
  /// a 1-D dataset, unlimited, chunked. Throws DatasetError for a repeated name, a field outside the record or
  /// overlapping another, or an HDF5 error.
  TableHandle add_table(const std::string& name, const TableSchema& schema, std::size_t record_size,
                        const TableOptions& options = {});

  /// Appends `count` records of the table's record_size bytes each, contiguous at `records`. Buffered: rows reach
  /// the file in chunk-aligned batches, or at flush()/close(). Throws DatasetError on a bad handle or an HDF5 error;
  /// after a write error every later append() and flush() throws it again (what reached the file is unknown).
  void append(TableHandle table, const void* records, std::size_t count);

  /// Appends one record; `Record` must be the table's record type (its size is checked).
  template <class Record>
  void append_record(TableHandle table, const Record& record) {
    static_assert(std::is_trivially_copyable_v<Record>, "records are copied as bytes");
    check_record_size(table, sizeof(Record));
    append(table, &record, 1);
  }

  /// Writes every buffered row of every table and flushes HDF5's metadata (H5Fflush) to the operating system.
  void flush();

  /// Like flush(), but each table's last, partly filled chunk stays buffered: the file gets every complete chunk
  /// and the metadata that makes them readable (H5Fflush). Every chunk is then compressed once, instead of once
  /// per flush() that finds it partly filled; a crash loses at most chunk_rows rows per table (the recorder gets
  /// them back from the writers' DDS history).
  void flush_complete_chunks();

  /// Puts the rows of `table` in the order of the uint64 at byte `key_offset` of each record (stable: rows with one
  /// key keep their order): flush(), then the whole table is read, sorted and written back in place. For a table
  /// whose rows arrived out of order (the recorder calls it before close() only then).
  void sort_rows(TableHandle table, std::size_t key_offset);

  /// flush(), then closes the file; a second close() does nothing. The handles are released even if it throws.
  /// After an earlier write error, close() only releases the handles (the buffered rows are not written).
  void close();

  bool is_open() const;
  /// The file's path as given to create(); empty for a moved-from writer.
  const std::string& path() const;
  /// Rows appended to `table` so far (written or buffered).
  std::uint64_t rows(TableHandle table) const;

 private:
  struct Impl;
  explicit DatasetWriter(std::unique_ptr<Impl> impl);
  void check_record_size(TableHandle table, std::size_t size) const;
  std::unique_ptr<Impl> impl_;
};

/// Reads every row of table `/name` of the HDF5 file `path` into records laid out as `schema` with `record_size`
/// bytes each (HDF5 converts by field name, so the file's packed layout is read into the C++ struct). Opens the file
/// read-only without taking HDF5's lock: it may be a file another recorder left when it was killed. Throws
/// DatasetError when the file or table cannot be read. Returns the rows as bytes (rows * record_size).
std::vector<unsigned char> read_table(const std::string& path, const std::string& name, const TableSchema& schema,
                                      std::size_t record_size);

/// read_table() into a vector of `Record`.
template <class Record>
std::vector<Record> read_records(const std::string& path, const std::string& name, const TableSchema& schema) {
  static_assert(std::is_trivially_copyable_v<Record>, "records are copied as bytes");
  const std::vector<unsigned char> bytes = read_table(path, name, schema, sizeof(Record));
  std::vector<Record> records(bytes.size() / sizeof(Record));
  if (!records.empty()) std::memcpy(records.data(), bytes.data(), records.size() * sizeof(Record));
  return records;
}

}  // namespace helisim::recorder
