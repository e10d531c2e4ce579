// HDF5 datasets for the recorder: a thin RAII layer over the libhdf5 C API.
#include "dataset_writer.hpp"

#include <hdf5.h>
#include <libdeflate.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <system_error>

namespace helisim::recorder {
namespace {

namespace fs = std::filesystem;

/// Turns HDF5's automatic error printing off for the calling thread (the setting is per thread in a thread-safe
/// libhdf5) for the scope's lifetime, and restores what was there before.
class QuietErrors {
 public:
  QuietErrors() {
    saved_ = H5Eget_auto2(H5E_DEFAULT, &func_, &data_) >= 0;
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietErrors() {
    if (saved_) H5Eset_auto2(H5E_DEFAULT, func_, data_);
  }
  QuietErrors(const QuietErrors&) = delete;
  QuietErrors& operator=(const QuietErrors&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
  bool saved_ = false;
};

herr_t collect_frame(unsigned /*n*/, const H5E_error2_t* err, void* client_data) {
  auto* frames = static_cast<std::vector<std::string>*>(client_data);
  std::string frame = err->func_name ? std::string(err->func_name) + "(): " : std::string();
  std::string desc = err->desc ? err->desc : "";
  std::replace(desc.begin(), desc.end(), '\n', ' ');  // sec2's messages carry ctime()'s newline
  frame += desc;
  char minor[160] = "";
  if (H5Eget_msg(err->min_num, nullptr, minor, sizeof minor) > 0 && minor[0] != '\0') frame += std::string(" (") + minor + ")";
  frames->push_back(std::move(frame));
  return 0;
}

/// The HDF5 error stack of the calling thread as text, innermost (the cause) first; clears it. Call it right after
/// the failing call: any HDF5 API call clears the stack.
std::string take_hdf5_error() {
  const hid_t stack = H5Eget_current_stack();  // a copy; the thread's stack is cleared
  if (stack < 0) return "no HDF5 error information";
  std::vector<std::string> frames;
  H5Ewalk2(stack, H5E_WALK_UPWARD, collect_frame, &frames);
  H5Eclose_stack(stack);
  if (frames.empty()) return "no HDF5 error information";
  std::string text = frames.front();
  if (frames.size() > 1) {
    text += " [HDF5 stack:";
    for (std::size_t i = 1; i < frames.size(); ++i) text += (i == 1 ? " " : "; ") + frames[i];
    text += "]";
  }
  return text;
}

[[noreturn]] void fail_hdf5(const std::string& what) { throw DatasetError(what + ": " + take_hdf5_error()); }

/// Owns an HDF5 identifier; closes it with H5Idec_ref (works for every kind of id).
class Id {
 public:
  Id() = default;
  explicit Id(hid_t id) : id_(id) {}
  Id(Id&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)) {}
  Id& operator=(Id&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
    }
    return *this;
  }
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  ~Id() { reset(); }
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  /// Closes now; returns false (with the HDF5 error on the stack) if closing failed.
  bool reset() {
    bool ok = true;
    if (id_ >= 0) ok = H5Idec_ref(id_) >= 0;
    id_ = H5I_INVALID_HID;
    return ok;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
};

/// Checks an id returned by HDF5 and takes ownership of it.
Id checked(hid_t id, const std::string& what) {
  if (id < 0) fail_hdf5(what);
  return Id(id);
}

void check(herr_t status, const std::string& what) {
  if (status < 0) fail_hdf5(what);
}

hid_t native_type(FieldType t) {
  switch (t) {
    case FieldType::Float64: return H5T_NATIVE_DOUBLE;
    case FieldType::Int64: return H5T_NATIVE_INT64;
    case FieldType::UInt64: return H5T_NATIVE_UINT64;
    case FieldType::Int32: return H5T_NATIVE_INT32;
    case FieldType::UInt32: return H5T_NATIVE_UINT32;
    case FieldType::UInt8: return H5T_NATIVE_UINT8;
  }
  throw DatasetError("unknown field type");
}

hid_t file_type(FieldType t) {
  switch (t) {
    case FieldType::Float64: return H5T_IEEE_F64LE;
    case FieldType::Int64: return H5T_STD_I64LE;
    case FieldType::UInt64: return H5T_STD_U64LE;
    case FieldType::Int32: return H5T_STD_I32LE;
    case FieldType::UInt32: return H5T_STD_U32LE;
    case FieldType::UInt8: return H5T_STD_U8LE;
  }
  throw DatasetError("unknown field type");
}

/// The element type of a field, or its array type; owned by the caller.
Id member_type(const Field& f, bool in_file, const std::string& where) {
  const hid_t base = in_file ? file_type(f.type) : native_type(f.type);
  if (f.count == 1) return checked(H5Tcopy(base), where + ": copying the type of field '" + f.name + "'");
  const hsize_t dims[1] = {static_cast<hsize_t>(f.count)};
  return checked(H5Tarray_create2(base, 1, dims), where + ": array type of field '" + f.name + "'");
}

/// The compound type: in memory at the record's offsets and size, in the file packed in field order.
Id compound_type(const TableSchema& schema, std::size_t record_size, bool in_file, const std::string& where) {
  std::size_t size = record_size;
  if (in_file) {
    size = 0;
    for (const Field& f : schema.fields()) size += f.size();
  }
  Id type = checked(H5Tcreate(H5T_COMPOUND, size), where + ": creating the compound type");
  std::size_t packed = 0;
  for (const Field& f : schema.fields()) {
    Id member = member_type(f, in_file, where);
    check(H5Tinsert(type.get(), f.name.c_str(), in_file ? packed : f.offset, member.get()),
          where + ": inserting field '" + f.name + "'");
    packed += f.size();
  }
  return type;
}

bool deflate_available() {
  if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) <= 0) return false;
  unsigned int info = 0;
  return H5Zget_filter_info(H5Z_FILTER_DEFLATE, &info) >= 0 && (info & H5Z_FILTER_CONFIG_ENCODE_ENABLED) != 0;
}

bool host_is_little_endian() {
  const std::uint16_t one = 1;
  unsigned char first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

constexpr H5Z_filter_t kLz4Filter = 32004;  // The HDF Group's registry of filter identifiers

bool exists_or_dangling(const fs::path& p) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(p, ec);
  if (ec && ec != std::errc::no_such_file_or_directory) {
    throw DatasetError("cannot check whether '" + p.string() + "' exists: " + ec.message());
  }
  return fs::exists(st);
}

std::atomic<std::uint32_t> next_writer_id{1};

}  // namespace

bool lz4_available() {
  // The first call makes libhdf5 search its plugin directory for the filter.
  if (H5Zfilter_avail(kLz4Filter) <= 0) return false;
  unsigned int info = 0;
  return H5Zget_filter_info(kLz4Filter, &info) >= 0 && (info & H5Z_FILTER_CONFIG_ENCODE_ENABLED) != 0;
}

bool parse_compression(const std::string& spec, TableOptions& options) {
  if (spec == "lz4") {
    options.lz4 = true;
    options.gzip_level = 0;
    return true;
  }
  if (spec.size() != 1 || spec[0] < '0' || spec[0] > '9') return false;
  options.lz4 = false;
  options.gzip_level = spec[0] - '0';
  return true;
}

FileExistsError::FileExistsError(const std::string& path)
    : DatasetError("'" + path + "' exists: the dataset writer never overwrites a file (pick a new name, e.g. "
                   "next_free_path())"),
      path_(path) {}

std::string next_free_path(const std::string& path) {
  const fs::path p(path);
  if (!exists_or_dangling(p)) return path;
  const fs::path stem = p.parent_path() / p.stem();
  const std::string ext = p.extension().string();
  for (unsigned long n = 1; n < 1000000; ++n) {
    fs::path candidate = stem;
    candidate += "." + std::to_string(n) + ext;
    if (!exists_or_dangling(candidate)) return candidate.string();
  }
  throw DatasetError("no free name next to '" + path + "' (tried " + path + " and up to .999999)");
}

TableSchema& TableSchema::add(std::string name, std::size_t offset, FieldType type, std::size_t count) {
  if (name.empty()) throw DatasetError("table schema: a field needs a name");
  if (count == 0) throw DatasetError("table schema: field '" + name + "' has count 0");
  if (count > (std::size_t{1} << 24)) throw DatasetError("table schema: field '" + name + "' is too long");
  for (const Field& f : fields_) {
    if (f.name == name) throw DatasetError("table schema: field '" + name + "' is given twice");
  }
  fields_.push_back(Field{std::move(name), offset, type, count});
  return *this;
}

struct DatasetWriter::Impl {
  struct Table {
    std::string name;
    Id dataset;
    Id memory_type;
    /// Transfer properties: a type-conversion buffer of one chunk. HDF5's default (1 MiB, allocated and cleared
    /// on every H5Dwrite that converts the padded record to the packed file type) cost more than the write.
    Id transfer;
    std::size_t record_size = 0;
    std::size_t chunk_rows = 0;
    std::uint64_t rows_written = 0;
    std::vector<unsigned char> buffer;  // chunk_rows records
    std::size_t buffered = 0;           // rows in buffer
    /// The gzip fast path for whole chunks (see write_chunks): the record's fields as (offset in memory, size),
    /// in file order; the packed and shuffled chunk; its compressed bytes. Empty when the table is not gzip.
    std::vector<std::pair<std::size_t, std::size_t>> file_fields;
    std::size_t file_record_size = 0;
    std::vector<unsigned char> packed, shuffled, compressed;
    std::unique_ptr<libdeflate_compressor, void (*)(libdeflate_compressor*)> deflater{nullptr,
                                                                                      libdeflate_free_compressor};
  };

  std::string path;
  std::uint32_t id = 0;
  Id file;
  std::vector<Table> tables;
  std::optional<std::string> failure;  // the first write error: every later write reports it

  Table& table(TableHandle h, const char* what) {
    if (!file.valid()) throw DatasetError(std::string(what) + ": the writer of '" + path + "' is closed");
    if (h.writer_id != id || h.index >= tables.size()) {
      throw DatasetError(std::string(what) + ": the table handle is not one of the writer of '" + path + "'");
    }
    return tables[h.index];
  }

  void check_writable(const char* what) const {
    if (failure) throw DatasetError(std::string(what) + ": the writer of '" + path + "' failed earlier: " + *failure);
  }

  /// Writes rows [rows_written, rows_written + n) of `t` from `data`.
  void write_rows(Table& t, const void* data, std::size_t n) {
    if (t.deflater && t.rows_written % t.chunk_rows == 0 && n % t.chunk_rows == 0) {
      write_chunks(t, static_cast<const unsigned char*>(data), n / t.chunk_rows);
      return;
    }
    QuietErrors quiet;
    const std::string where = "writing " + std::to_string(n) + " rows to table '" + t.name + "' of '" + path + "'";
    const hsize_t start[1] = {t.rows_written};
    const hsize_t count[1] = {n};
    const hsize_t new_size[1] = {t.rows_written + n};
    check(H5Dset_extent(t.dataset.get(), new_size), where + ": extending the dataset");
    Id file_space = checked(H5Dget_space(t.dataset.get()), where);
    check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr), where);
    Id memory_space = checked(H5Screate_simple(1, count, nullptr), where);
    check(H5Dwrite(t.dataset.get(), t.memory_type.get(), memory_space.get(), file_space.get(), t.transfer.get(), data),
          where);
    t.rows_written += n;
  }

  /// Whole chunks of a gzip table, compressed here and stored with H5Dwrite_chunk. The bytes are what the
  /// dataset's own pipeline (shuffle, then deflate in the zlib format, RFC 1950) would store, so every HDF5 reader
  /// decodes them with its zlib; libdeflate only compresses them in about half of zlib's time (docs/datasets.md).
  void write_chunks(Table& t, const unsigned char* data, std::size_t chunks) {
    QuietErrors quiet;
    const std::string where = "writing " + std::to_string(chunks * t.chunk_rows) + " rows to table '" + t.name +
                              "' of '" + path + "'";
    const std::size_t rows = t.chunk_rows, size = t.file_record_size;
    const hsize_t new_size[1] = {t.rows_written + chunks * rows};
    check(H5Dset_extent(t.dataset.get(), new_size), where + ": extending the dataset");
    for (std::size_t c = 0; c < chunks; ++c, data += rows * t.record_size) {
      // The record packed in field order, as the file type has it (little-endian, no padding).
      unsigned char* out = t.packed.data();
      for (std::size_t r = 0; r < rows; ++r) {
        const unsigned char* record = data + r * t.record_size;
        for (const auto& [offset, bytes] : t.file_fields) {
          std::memcpy(out, record + offset, bytes);
          out += bytes;
        }
      }
      // HDF5's shuffle filter with the element size of the whole record: byte j of every record, then j + 1.
      for (std::size_t j = 0; j < size; ++j) {
        unsigned char* column = t.shuffled.data() + j * rows;
        const unsigned char* in = t.packed.data() + j;
        for (std::size_t r = 0; r < rows; ++r) column[r] = in[r * size];
      }
      const std::size_t stored = libdeflate_zlib_compress(t.deflater.get(), t.shuffled.data(), t.shuffled.size(),
                                                          t.compressed.data(), t.compressed.size());
      if (stored == 0) throw DatasetError(where + ": compressing chunk " + std::to_string(c) + " failed");
      const hsize_t offset[1] = {t.rows_written};
      check(H5Dwrite_chunk(t.dataset.get(), H5P_DEFAULT, 0, offset, stored, t.compressed.data()), where);
      t.rows_written += rows;
    }
  }

  void write_buffer(Table& t) {
    if (t.buffered == 0) return;
    write_rows(t, t.buffer.data(), t.buffered);
    t.buffered = 0;
  }

  /// Runs `body`; an error in it fails the writer for good (the file's state is then unknown).
  template <class Body>
  void writing(Body&& body) {
    try {
      body();
    } catch (const DatasetError& e) {
      failure = e.what();
      throw;
    } catch (const std::exception& e) {
      failure = e.what();
      throw DatasetError(e.what());
    }
  }
};

DatasetWriter::DatasetWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DatasetWriter::DatasetWriter(DatasetWriter&& other) noexcept = default;

DatasetWriter& DatasetWriter::operator=(DatasetWriter&& other) {
  if (this != &other) {
    close();
    impl_ = std::move(other.impl_);
  }
  return *this;
}

DatasetWriter::~DatasetWriter() {
  if (!is_open()) return;
  try {
    close();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "helisim DatasetWriter: closing '%s': %s\n", impl_->path.c_str(), e.what());
  }
}

DatasetWriter DatasetWriter::create(const std::string& path, const Metadata& metadata, const WriterOptions& options) {
  QuietErrors quiet;
  if (path.empty()) throw DatasetError("DatasetWriter::create: empty path");
  if (exists_or_dangling(path)) throw FileExistsError(path);
  for (std::size_t i = 0; i < metadata.text.size() + metadata.numbers.size(); ++i) {
    const std::string& name = i < metadata.text.size() ? metadata.text[i].first
                                                       : metadata.numbers[i - metadata.text.size()].first;
    if (name.empty()) throw DatasetError("creating '" + path + "': a metadata attribute needs a name");
    if (i < metadata.text.size() && metadata.text[i].second.find('\0') != std::string::npos) {
      throw DatasetError("creating '" + path + "': metadata attribute '" + name + "' has a NUL byte");
    }
    for (std::size_t j = 0; j < i; ++j) {
      const std::string& other = j < metadata.text.size() ? metadata.text[j].first
                                                          : metadata.numbers[j - metadata.text.size()].first;
      if (other == name) throw DatasetError("creating '" + path + "': metadata attribute '" + name + "' is given twice");
    }
  }

  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->id = next_writer_id.fetch_add(1);
  {
    Id fapl = checked(H5Pcreate(H5P_FILE_ACCESS), "creating '" + path + "'");
    // The 1.8 format: no superblock-v3 "file is open for writing" flag, so a file left by a crash stays readable
    // without h5clear, by any HDF5 since 1.8.
    check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_EARLIEST, H5F_LIBVER_V18), "creating '" + path + "'");
#if H5_VERSION_GE(1, 10, 7) && !(H5_VERS_MAJOR == 1 && H5_VERS_MINOR == 12 && H5_VERS_RELEASE == 0)
    if (options.allow_readers_while_open) {
      check(H5Pset_file_locking(fapl.get(), false, true), "creating '" + path + "'");
    }
#else
    (void)options;
#endif
    // H5F_ACC_EXCL is open(O_CREAT | O_EXCL): an existing file is never truncated, even one created just now.
    const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, fapl.get());
    if (file < 0) {
      const std::string error = take_hdf5_error();
      if (exists_or_dangling(path)) throw FileExistsError(path);
      throw DatasetError("creating '" + path + "': " + error);
    }
    impl->file = Id(file);
  }
  // From here on a failure leaves a partial file behind; it is the caller's name and it is not removed.
  const hid_t root = impl->file.get();
  {
    Id scalar = checked(H5Screate(H5S_SCALAR), "writing metadata to '" + path + "'");
    Id string_type = checked(H5Tcopy(H5T_C_S1), "writing metadata to '" + path + "'");
    check(H5Tset_size(string_type.get(), H5T_VARIABLE), "writing metadata to '" + path + "'");
    check(H5Tset_cset(string_type.get(), H5T_CSET_UTF8), "writing metadata to '" + path + "'");
    for (const auto& [name, value] : metadata.text) {
      const std::string where = "writing metadata attribute '" + name + "' to '" + path + "'";
      Id attr = checked(H5Acreate2(root, name.c_str(), string_type.get(), scalar.get(), H5P_DEFAULT, H5P_DEFAULT),
                        where);
      const char* text = value.c_str();
      check(H5Awrite(attr.get(), string_type.get(), &text), where);
    }
    for (const auto& [name, value] : metadata.numbers) {
      const std::string where = "writing metadata attribute '" + name + "' to '" + path + "'";
      Id attr = checked(H5Acreate2(root, name.c_str(), H5T_IEEE_F64LE, scalar.get(), H5P_DEFAULT, H5P_DEFAULT), where);
      check(H5Awrite(attr.get(), H5T_NATIVE_DOUBLE, &value), where);
    }
  }
  return DatasetWriter(std::move(impl));
}

TableHandle DatasetWriter::add_table(const std::string& name, const TableSchema& schema, std::size_t record_size,
                                     const TableOptions& options) {
  QuietErrors quiet;
  const std::string where = "adding table '" + name + "' to '" + path() + "'";
  if (!is_open()) throw DatasetError(where + ": the writer is closed");
  impl_->check_writable("add_table");
  if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..") {
    throw DatasetError(where + ": a table name must be non-empty, without '/'");
  }
  for (const auto& t : impl_->tables) {
    if (t.name == name) throw DatasetError(where + ": the file has this table already");
  }
  if (schema.fields().empty()) throw DatasetError(where + ": the schema has no fields");
  if (record_size == 0) throw DatasetError(where + ": record_size is 0");
  if (options.chunk_rows == 0) throw DatasetError(where + ": chunk_rows is 0");
  if (options.gzip_level < 0 || options.gzip_level > 9) throw DatasetError(where + ": gzip_level must be 0-9");
  if (options.lz4 && !lz4_available())
    throw DatasetError(where + ": the LZ4 filter (HDF5 plugin 32004, Debian package hdf5-filter-plugin) is not installed");
  if (options.chunk_rows > (std::size_t{1} << 32) / record_size) {
    throw DatasetError(where + ": a chunk of " + std::to_string(options.chunk_rows) + " rows is over 4 GiB");
  }
  // Fields inside the record and apart from each other (HDF5 checks too, with vaguer messages).
  std::vector<const Field*> by_offset;
  for (const Field& f : schema.fields()) {
    if (f.offset > record_size || f.size() > record_size - f.offset) {
      throw DatasetError(where + ": field '" + f.name + "' (bytes " + std::to_string(f.offset) + ".." +
                         std::to_string(f.offset + f.size()) + ") is outside the " + std::to_string(record_size) +
                         "-byte record");
    }
    by_offset.push_back(&f);
  }
  std::sort(by_offset.begin(), by_offset.end(), [](const Field* a, const Field* b) { return a->offset < b->offset; });
  for (std::size_t i = 1; i < by_offset.size(); ++i) {
    if (by_offset[i - 1]->offset + by_offset[i - 1]->size() > by_offset[i]->offset) {
      throw DatasetError(where + ": fields '" + by_offset[i - 1]->name + "' and '" + by_offset[i]->name + "' overlap");
    }
  }
  {
    const htri_t exists = H5Lexists(impl_->file.get(), name.c_str(), H5P_DEFAULT);
    if (exists < 0) fail_hdf5(where);
    if (exists > 0) throw DatasetError(where + ": the file has an object of this name already");
  }

  Impl::Table t;
  t.name = name;
  t.record_size = record_size;
  t.chunk_rows = options.chunk_rows;
  t.memory_type = compound_type(schema, record_size, false, where);
  {
    Id stored_type = compound_type(schema, record_size, true, where);
    const hsize_t dims[1] = {0};
    const hsize_t max_dims[1] = {H5S_UNLIMITED};
    const hsize_t chunk[1] = {options.chunk_rows};
    Id space = checked(H5Screate_simple(1, dims, max_dims), where);
    Id dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), where);
    check(H5Pset_chunk(dcpl.get(), 1, chunk), where + ": setting the chunk size");
    if (options.lz4) {
      check(H5Pset_shuffle(dcpl.get()), where + ": setting the shuffle filter");
      check(H5Pset_filter(dcpl.get(), kLz4Filter, H5Z_FLAG_MANDATORY, 0, nullptr), where + ": setting LZ4");
    } else if (options.gzip_level > 0 && deflate_available()) {
      check(H5Pset_shuffle(dcpl.get()), where + ": setting the shuffle filter");
      check(H5Pset_deflate(dcpl.get(), static_cast<unsigned>(options.gzip_level)), where + ": setting gzip");
    }
    t.dataset = checked(H5Dcreate2(impl_->file.get(), name.c_str(), stored_type.get(), space.get(), H5P_DEFAULT,
                                   dcpl.get(), H5P_DEFAULT),
                        where + ": creating the dataset");
  }
  t.transfer = checked(H5Pcreate(H5P_DATASET_XFER), where);
  check(H5Pset_buffer(t.transfer.get(), options.chunk_rows * record_size, nullptr, nullptr),
        where + ": setting the conversion buffer");
  t.buffer.resize(options.chunk_rows * record_size);
  if (!options.lz4 && options.gzip_level > 0 && deflate_available() && host_is_little_endian()) {
    for (const Field& f : schema.fields()) {
      t.file_fields.emplace_back(f.offset, f.size());
      t.file_record_size += f.size();
    }
    t.deflater.reset(libdeflate_alloc_compressor(options.gzip_level));
    if (!t.deflater) throw DatasetError(where + ": allocating the gzip compressor");
    t.packed.resize(options.chunk_rows * t.file_record_size);
    t.shuffled.resize(t.packed.size());
    t.compressed.resize(libdeflate_zlib_compress_bound(t.deflater.get(), t.packed.size()));
  }
  impl_->tables.push_back(std::move(t));
  return TableHandle{impl_->id, static_cast<std::uint32_t>(impl_->tables.size() - 1)};
}

void DatasetWriter::append(TableHandle table, const void* records, std::size_t count) {
  if (!impl_) throw DatasetError("append: the writer is moved-from");
  Impl::Table& t = impl_->table(table, "append");
  impl_->check_writable("append");
  if (count == 0) return;
  if (records == nullptr) throw DatasetError("append to table '" + t.name + "': records is null");
  impl_->writing([&] {
    const auto* p = static_cast<const unsigned char*>(records);
    while (count > 0) {
      // Rows up to the next chunk boundary: every write fills chunks from their start.
      const std::size_t to_boundary = t.chunk_rows - static_cast<std::size_t>((t.rows_written + t.buffered) % t.chunk_rows);
      if (t.buffered == 0 && count >= to_boundary) {
        // Whole chunks straight from the caller's memory.
        const std::size_t n = to_boundary + (count - to_boundary) / t.chunk_rows * t.chunk_rows;
        impl_->write_rows(t, p, n);
        p += n * t.record_size;
        count -= n;
        continue;
      }
      const std::size_t n = std::min(count, to_boundary);
      std::memcpy(t.buffer.data() + t.buffered * t.record_size, p, n * t.record_size);
      t.buffered += n;
      p += n * t.record_size;
      count -= n;
      if (n == to_boundary) impl_->write_buffer(t);
    }
  });
}

void DatasetWriter::flush() {
  if (!is_open()) throw DatasetError("flush: the writer of '" + path() + "' is closed");
  impl_->check_writable("flush");
  QuietErrors quiet;
  impl_->writing([&] {
    for (auto& t : impl_->tables) impl_->write_buffer(t);
    check(H5Fflush(impl_->file.get(), H5F_SCOPE_GLOBAL), "flushing '" + impl_->path + "'");
  });
}

void DatasetWriter::flush_complete_chunks() {
  if (!is_open()) throw DatasetError("flush_complete_chunks: the writer of '" + path() + "' is closed");
  impl_->check_writable("flush_complete_chunks");
  QuietErrors quiet;
  // append() writes a table's buffer as soon as it fills a chunk: what is buffered is the partial chunk.
  impl_->writing([&] { check(H5Fflush(impl_->file.get(), H5F_SCOPE_GLOBAL), "flushing '" + impl_->path + "'"); });
}

void DatasetWriter::sort_rows(TableHandle table, std::size_t key_offset) {
  flush();
  Impl::Table& t = impl_->table(table, "sort_rows");
  if (key_offset + sizeof(std::uint64_t) > t.record_size)
    throw DatasetError("sort_rows of table '" + t.name + "': the key is outside the record");
  const std::size_t n = static_cast<std::size_t>(t.rows_written);
  if (n < 2) return;
  QuietErrors quiet;
  impl_->writing([&] {
    const std::string where = "sorting table '" + t.name + "' of '" + impl_->path + "'";
    std::vector<unsigned char> rows(n * t.record_size);
    check(H5Dread(t.dataset.get(), t.memory_type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data()), where);
    const auto key = [&](std::size_t i) {
      std::uint64_t k;
      std::memcpy(&k, rows.data() + i * t.record_size + key_offset, sizeof k);
      return k;
    };
    std::vector<std::size_t> order(n);
    for (std::size_t i = 0; i < n; ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return key(a) < key(b); });
    std::vector<unsigned char> sorted(rows.size());
    for (std::size_t i = 0; i < n; ++i)
      std::memcpy(sorted.data() + i * t.record_size, rows.data() + order[i] * t.record_size, t.record_size);
    check(H5Dwrite(t.dataset.get(), t.memory_type.get(), H5S_ALL, H5S_ALL, t.transfer.get(), sorted.data()), where);
  });
}

void DatasetWriter::close() {
  if (!is_open()) return;
  QuietErrors quiet;
  std::optional<DatasetError> error;
  if (!impl_->failure) {
    try {
      flush();
    } catch (const DatasetError& e) {
      error = e;
    }
  }
  // Release everything, whatever happened; report the first error.
  for (auto& t : impl_->tables) {
    if (!t.dataset.reset() && !error) error = DatasetError("closing table '" + t.name + "': " + take_hdf5_error());
    t.memory_type.reset();
  }
  if (!impl_->file.reset() && !error) error = DatasetError("closing '" + impl_->path + "': " + take_hdf5_error());
  impl_->tables.clear();
  if (error) throw *error;
}

bool DatasetWriter::is_open() const { return impl_ && impl_->file.valid(); }

const std::string& DatasetWriter::path() const {
  static const std::string none;
  return impl_ ? impl_->path : none;
}

std::uint64_t DatasetWriter::rows(TableHandle table) const {
  if (!impl_) throw DatasetError("rows: the writer is moved-from");
  const Impl::Table& t = impl_->table(table, "rows");
  return t.rows_written + t.buffered;
}

void DatasetWriter::check_record_size(TableHandle table, std::size_t size) const {
  if (!impl_) throw DatasetError("append: the writer is moved-from");
  const Impl::Table& t = impl_->table(table, "append");
  if (size != t.record_size) {
    throw DatasetError("append to table '" + t.name + "': a record of " + std::to_string(size) +
                       " bytes, the table's are " + std::to_string(t.record_size));
  }
}

std::vector<unsigned char> read_table(const std::string& path, const std::string& name, const TableSchema& schema,
                                      std::size_t record_size) {
  QuietErrors quiet;
  const std::string where = "reading '" + path + "' table '" + name + "'";
  Id fapl = checked(H5Pcreate(H5P_FILE_ACCESS), where);
#if H5_VERSION_GE(1, 10, 7) && !(H5_VERS_MAJOR == 1 && H5_VERS_MINOR == 12 && H5_VERS_RELEASE == 0)
  check(H5Pset_file_locking(fapl.get(), false, true), where);
#endif
  Id file = checked(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()), where + ": opening the file");
  Id dataset = checked(H5Dopen2(file.get(), name.c_str(), H5P_DEFAULT), where + ": opening the table");
  Id space = checked(H5Dget_space(dataset.get()), where);
  if (H5Sget_simple_extent_ndims(space.get()) != 1) throw DatasetError(where + ": not a 1-D table");
  hsize_t rows = 0;
  check(H5Sget_simple_extent_dims(space.get(), &rows, nullptr), where);
  std::vector<unsigned char> bytes(static_cast<std::size_t>(rows) * record_size);
  if (rows == 0) return bytes;
  const Id memory_type = compound_type(schema, record_size, false, where);
  check(H5Dread(dataset.get(), memory_type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()), where + ": reading rows");
  return bytes;
}

}  // namespace helisim::recorder
