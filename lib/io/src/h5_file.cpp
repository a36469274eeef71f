#include "handpose/io/h5_file.hpp"

#include <H5Cpp.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <type_traits>
#include <utility>

#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/input_limits.hpp"

namespace handpose::io {
namespace fs = std::filesystem;

namespace {

// Datasets up to this size stay contiguous: compressing them saves little and chunk
// indexing costs more than it saves.
constexpr hsize_t kContiguousMaxBytes = 64 * 1024;
// Chunks keep whole trailing blocks (rows, frames) while they stay below kChunkMaxBytes and
// are otherwise cut to about kChunkTargetBytes, so a chunk is 512 KiB .. 1 MiB.
constexpr hsize_t kChunkTargetBytes = 512 * 1024;
constexpr hsize_t kChunkMaxBytes = 1024 * 1024;
constexpr int kDeflateLevel = 4;

template <H5Element T>
const H5::PredType& NativeType() {
  if constexpr (std::same_as<T, double>) return H5::PredType::NATIVE_DOUBLE;
  if constexpr (std::same_as<T, float>) return H5::PredType::NATIVE_FLOAT;
  if constexpr (std::same_as<T, std::int8_t>) return H5::PredType::NATIVE_INT8;
  if constexpr (std::same_as<T, std::uint8_t>) return H5::PredType::NATIVE_UINT8;
  if constexpr (std::same_as<T, std::int16_t>) return H5::PredType::NATIVE_INT16;
  if constexpr (std::same_as<T, std::uint16_t>) return H5::PredType::NATIVE_UINT16;
  if constexpr (std::same_as<T, std::int32_t>) return H5::PredType::NATIVE_INT32;
  if constexpr (std::same_as<T, std::uint32_t>) return H5::PredType::NATIVE_UINT32;
  if constexpr (std::same_as<T, std::int64_t>) return H5::PredType::NATIVE_INT64;
  if constexpr (std::same_as<T, std::uint64_t>) return H5::PredType::NATIVE_UINT64;
}

// The on-disk type is fixed little-endian so that the contract does not depend on the writer.
template <H5Element T>
const H5::PredType& FileType() {
  if constexpr (std::same_as<T, double>) return H5::PredType::IEEE_F64LE;
  if constexpr (std::same_as<T, float>) return H5::PredType::IEEE_F32LE;
  if constexpr (std::same_as<T, std::int8_t>) return H5::PredType::STD_I8LE;
  if constexpr (std::same_as<T, std::uint8_t>) return H5::PredType::STD_U8LE;
  if constexpr (std::same_as<T, std::int16_t>) return H5::PredType::STD_I16LE;
  if constexpr (std::same_as<T, std::uint16_t>) return H5::PredType::STD_U16LE;
  if constexpr (std::same_as<T, std::int32_t>) return H5::PredType::STD_I32LE;
  if constexpr (std::same_as<T, std::uint32_t>) return H5::PredType::STD_U32LE;
  if constexpr (std::same_as<T, std::int64_t>) return H5::PredType::STD_I64LE;
  if constexpr (std::same_as<T, std::uint64_t>) return H5::PredType::STD_U64LE;
}

template <H5Element T>
std::string TypeName() {
  if constexpr (std::is_floating_point_v<T>) return fmt::format("float{}", 8 * sizeof(T));
  else return fmt::format("{}int{}", std::is_signed_v<T> ? "" : "u", 8 * sizeof(T));
}

H5::StrType VarStringType() {
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  type.setCset(H5T_CSET_UTF8);
  return type;
}

// The innermost message on HDF5's error stack ("truncated file: eof = ..."), which says far
// more than the C++ wrapper's "H5File constructor failed".
herr_t CollectError(unsigned n, const H5E_error2_t* err, void* out) {
  auto* text = static_cast<std::string*>(out);
  if (n == 0 && err->desc != nullptr) *text = err->desc;
  return 0;
}

std::string DescribeH5(const H5::Exception& e) {
  std::string innermost;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, CollectError, &innermost);
  H5Eclear2(H5E_DEFAULT);
  std::string detail = e.getDetailMsg();
  if (innermost.empty()) return detail;
  return fmt::format("{} ({})", innermost, detail);
}

// Splits "/a/b" or "a/b" into {"a", "b"}; rejects empty, "." and ".." components so that a
// typo cannot silently address another object.
std::vector<std::string> SplitPath(const std::string& path, const std::string& file) {
  std::vector<std::string> parts;
  std::size_t start = (!path.empty() && path[0] == '/') ? 1 : 0;
  if (start == path.size()) return parts;  // "/" or "".
  while (true) {
    const std::size_t slash = path.find('/', start);
    std::string part = path.substr(start, slash == std::string::npos ? std::string::npos
                                                                        : slash - start);
    if (part.empty() || part == "." || part == "..")
      throw Error(fmt::format("{}: invalid HDF5 object path '{}'", file, path));
    parts.push_back(std::move(part));
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return parts;
}

std::string JoinPath(const std::vector<std::string>& parts, std::size_t count) {
  std::string out;
  for (std::size_t i = 0; i < count; ++i) out += "/" + parts[i];
  return out.empty() ? "/" : out;
}

std::string Canonical(const std::string& path, const std::string& file) {
  const auto parts = SplitPath(path, file);
  return JoinPath(parts, parts.size());
}

std::string ShapeText(const H5Dims& dims) {
  std::string out = "(";
  for (std::size_t i = 0; i < dims.size(); ++i)
    out += fmt::format("{}{}", i ? ", " : "", dims[i]);
  return out + (dims.size() == 1 ? ",)" : ")");
}

hsize_t Product(const H5Dims& dims, std::size_t from = 0) {
  hsize_t n = 1;
  for (std::size_t i = from; i < dims.size(); ++i) n *= dims[i];
  return n;
}

// Small: contiguous. Large: chunked along the leading dimension (whole rows/frames when a
// frame is at most 1 MiB), byte-shuffled and deflated.
H5::DSetCreatPropList CreateProps(const H5Dims& dims, std::size_t element_bytes) {
  H5::DSetCreatPropList props;
  if (dims.empty() || Product(dims) * element_bytes <= kContiguousMaxBytes) return props;
  H5Dims chunk(dims.size(), 1);
  hsize_t inner = element_bytes;
  for (std::size_t i = dims.size(); i-- > 0;) {
    if (inner * dims[i] <= kChunkMaxBytes) {
      chunk[i] = dims[i];
      inner *= dims[i];
      continue;
    }
    chunk[i] = std::clamp<hsize_t>(kChunkTargetBytes / inner, 1, dims[i]);
    break;
  }
  props.setChunk(static_cast<int>(chunk.size()), chunk.data());
  if (H5Zfilter_avail(H5Z_FILTER_SHUFFLE) > 0) props.setShuffle();
  if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0) props.setDeflate(kDeflateLevel);
  return props;
}

void WriteStringAttr(H5::H5Object& obj, const std::string& key, const std::string& value) {
  if (obj.attrExists(key)) obj.removeAttr(key);
  const H5::StrType type = VarStringType();
  H5::Attribute attr = obj.createAttribute(key, type, H5::DataSpace(H5S_SCALAR));
  const char* ptr = value.c_str();
  attr.write(type, &ptr);
}

template <typename V>
void WriteNumericAttr(H5::H5Object& obj, const std::string& key, const H5::PredType& file_type,
                      const H5::PredType& mem_type, V value) {
  if (obj.attrExists(key)) obj.removeAttr(key);
  H5::Attribute attr = obj.createAttribute(key, file_type, H5::DataSpace(H5S_SCALAR));
  attr.write(mem_type, &value);
}

// Reads every string of a dataset or attribute, fixed or variable length. `read` hides the
// DataSet/Attribute difference in argument order.
std::vector<std::string> ReadStringValues(
    const H5::StrType& file_type, const H5::DataSpace& space,
    const std::function<void(void*, const H5::DataType&)>& read) {
  const auto count = static_cast<std::size_t>(space.getSimpleExtentNpoints());
  std::vector<std::string> out;
  out.reserve(count);
  if (count == 0) return out;
  if (file_type.isVariableStr()) {
    H5::StrType mem(H5::PredType::C_S1, H5T_VARIABLE);
    mem.setCset(file_type.getCset());
    std::vector<char*> ptrs(count, nullptr);
    read(ptrs.data(), mem);
    for (char* p : ptrs) out.emplace_back(p ? p : "");
    H5::DataSet::vlenReclaim(ptrs.data(), mem, space);
    return out;
  }
  const std::size_t width = file_type.getSize();
  H5::StrType mem(file_type);
  std::vector<char> buffer(count * width);
  read(buffer.data(), mem);
  const bool space_pad = file_type.getStrpad() == H5T_STR_SPACEPAD;
  for (std::size_t i = 0; i < count; ++i) {
    std::string s(buffer.data() + i * width, width);
    s.resize(std::min(s.find('\0'), s.size()));
    if (space_pad) s.erase(s.find_last_not_of(' ') + 1);
    out.push_back(std::move(s));
  }
  return out;
}

// Whether a stored type of class `cls` can be read as T without losing values.
template <H5Element T>
bool Convertible(const H5::DataType& type) {
  const H5T_class_t cls = type.getClass();
  if constexpr (std::is_floating_point_v<T>) {
    return cls == H5T_FLOAT;
  } else {
    if (cls != H5T_INTEGER) return false;
    const bool stored_signed = H5Tget_sign(type.getId()) == H5T_SGN_2;
    const std::size_t stored = type.getSize();
    if (stored_signed == std::is_signed_v<T>) return stored <= sizeof(T);
    return !stored_signed && stored < sizeof(T);  // uint8 -> int16 fits, int8 -> uint8 does not.
  }
}

std::string DescribeType(const H5::DataType& type) {
  switch (type.getClass()) {
    case H5T_FLOAT: return fmt::format("float{}", 8 * type.getSize());
    case H5T_INTEGER:
      return fmt::format("{}int{}", H5Tget_sign(type.getId()) == H5T_SGN_2 ? "" : "u",
                         8 * type.getSize());
    case H5T_STRING: return "string";
    case H5T_COMPOUND: return "compound";
    case H5T_ENUM: return "enum";
    case H5T_ARRAY: return "array";
    case H5T_OPAQUE: return "opaque";
    default: return fmt::format("HDF5 type class {}", static_cast<int>(type.getClass()));
  }
}

template <H5Element T>
std::string ExpectedTypeText() {
  if constexpr (std::is_floating_point_v<T>) return "a floating-point dtype";
  else return fmt::format("an integer dtype that fits {}", TypeName<T>());
}

// H5Lexists fails (instead of answering false) when an intermediate group is missing, so the
// path is checked one component at a time.
bool PathExists(const H5::H5File& file, const std::vector<std::string>& parts) {
  for (std::size_t i = 1; i <= parts.size(); ++i) {
    const std::string prefix = JoinPath(parts, i);
    if (!file.nameExists(prefix)) return false;
    if (i < parts.size() && file.childObjType(prefix) != H5O_TYPE_GROUP) return false;
  }
  return true;
}

H5Dims DimsOf(const H5::DataSpace& space) {
  const int rank = space.getSimpleExtentNdims();
  H5Dims dims(static_cast<std::size_t>(rank));
  if (rank > 0) space.getSimpleExtentDims(dims.data());
  return dims;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

struct H5Writer::Impl {
  AtomicOutput out;  // Declared first: destroyed last, after the file is closed.
  H5::H5File file;
  std::string name;  // The final path, for messages.
  bool committed = false;

  explicit Impl(const fs::path& path) : out(path), name(path.string()) {
    H5::Exception::dontPrint();
    try {
      file = H5::H5File(out.temp_path().string(), H5F_ACC_TRUNC);
    } catch (const H5::Exception& e) {
      throw IoError(fmt::format("{}: cannot create HDF5 file: {}", name, DescribeH5(e)));
    }
  }
  ~Impl() {
    try {
      file.close();
    } catch (...) {  // Nothing to report: the temporary is deleted next.
    }
  }

  // Runs `f` translating HDF5 failures into IoError naming the file and the object.
  template <typename F>
  void Guard(const std::string& object, F&& f) {
    if (committed) throw Error(fmt::format("{}: {}: writer already committed", name, object));
    try {
      f();
    } catch (const H5::Exception& e) {
      throw IoError(fmt::format("{}: {}: HDF5 write failed: {}", name, object, DescribeH5(e)));
    }
  }

  // Creates the groups along parts[0..count) that are missing.
  void EnsureGroups(const std::vector<std::string>& parts, std::size_t count) {
    for (std::size_t i = 1; i <= count; ++i) {
      const std::string prefix = JoinPath(parts, i);
      if (!file.nameExists(prefix)) {
        file.createGroup(prefix);
      } else if (file.childObjType(prefix) != H5O_TYPE_GROUP) {
        throw Error(fmt::format("{}: {}: is a dataset, cannot hold children", name, prefix));
      }
    }
  }

  // Parents created; throws if the dataset exists (datasets are written once).
  std::string PrepareDataset(const std::string& path) {
    const auto parts = SplitPath(path, name);
    if (parts.empty()) throw Error(fmt::format("{}: a dataset needs a name", name));
    EnsureGroups(parts, parts.size() - 1);
    const std::string full = JoinPath(parts, parts.size());
    if (file.nameExists(full)) throw Error(fmt::format("{}: {}: already written", name, full));
    return full;
  }

  template <typename F>
  void WithObject(const std::string& object_path, F&& f) {
    const auto parts = SplitPath(object_path, name);
    const std::string full = JoinPath(parts, parts.size());
    if (parts.empty()) {
      H5::Group root = file.openGroup("/");
      f(root);
      return;
    }
    if (!PathExists(file, parts) || file.childObjType(full) == H5O_TYPE_GROUP) {
      EnsureGroups(parts, parts.size());
      H5::Group group = file.openGroup(full);
      f(group);
    } else {
      H5::DataSet ds = file.openDataSet(full);
      f(ds);
    }
  }

  template <H5Element T>
  void WriteArray(const std::string& path, const T* data, const H5Dims& dims,
                  const std::string& units) {
    Guard(path, [&] {
      const std::string full = PrepareDataset(path);
      if (data == nullptr && Product(dims) > 0)
        throw Error(fmt::format("{}: {}: null data for shape {}", name, full, ShapeText(dims)));
      const H5::DataSpace space = dims.empty() ? H5::DataSpace(H5S_SCALAR)
                                               : H5::DataSpace(static_cast<int>(dims.size()),
                                                               dims.data());
      H5::DataSet ds = file.createDataSet(full, FileType<T>(), space, CreateProps(dims, sizeof(T)));
      if (Product(dims) > 0) ds.write(data, NativeType<T>());
      if (!units.empty()) WriteStringAttr(ds, "units", units);
    });
  }

  void WriteStringDataset(const std::string& path, const std::vector<std::string>& values,
                          bool scalar) {
    Guard(path, [&] {
      const std::string full = PrepareDataset(path);
      const H5Dims dims{values.size()};
      const H5::DataSpace space =
          scalar ? H5::DataSpace(H5S_SCALAR) : H5::DataSpace(1, dims.data());
      const H5::StrType type = VarStringType();
      H5::DataSet ds = file.createDataSet(full, type, space);
      std::vector<const char*> ptrs;
      ptrs.reserve(values.size());
      for (const auto& v : values) ptrs.push_back(v.c_str());
      if (!ptrs.empty()) ds.write(ptrs.data(), type);
    });
  }
};

H5Writer::H5Writer(const fs::path& path, const std::string& format, int format_version)
    : impl_(std::make_unique<Impl>(path)) {
  SetAttr("/", "format", format);
  SetAttr("/", "format_version", static_cast<std::int64_t>(format_version));
}

H5Writer::~H5Writer() = default;
H5Writer::H5Writer(H5Writer&&) noexcept = default;
H5Writer& H5Writer::operator=(H5Writer&&) noexcept = default;

const fs::path& H5Writer::path() const { return impl_->out.final_path(); }

void H5Writer::WriteProvenance(const Provenance& p) {
  CreateGroup("/provenance");
  const char* g = "/provenance";
  SetAttr(g, "tool", p.tool);
  SetAttr(g, "tool_version", p.tool_version);
  SetAttr(g, "git_commit", p.git_commit);
  SetAttr(g, "command_line", p.command_line);
  SetAttr(g, "created_utc", p.created_utc);
  impl_->Guard(g, [&] {
    H5::Group group = impl_->file.openGroup(g);
    WriteNumericAttr(group, "seed", H5::PredType::STD_U64LE, H5::PredType::NATIVE_UINT64, p.seed);
  });
  impl_->WriteStringDataset("/provenance/config_toml", {p.config_toml}, /*scalar=*/true);
  std::vector<std::string> paths, hashes;
  for (const auto& in : p.inputs) {
    paths.push_back(in.path);
    hashes.push_back(in.sha256);
  }
  WriteStrings("/provenance/input_paths", paths);
  WriteStrings("/provenance/input_sha256", hashes);
}

void H5Writer::WriteScalar(const std::string& name, double value, const std::string& units) {
  WriteArray<double>(name, &value, {}, units);
}

template <H5Element T>
void H5Writer::WriteArray(const std::string& name, const T* data, const H5Dims& dims,
                          const std::string& units) {
  impl_->WriteArray<T>(name, data, dims, units);
}

void H5Writer::WriteStrings(const std::string& name, const std::vector<std::string>& values) {
  impl_->WriteStringDataset(name, values, /*scalar=*/false);
}

void H5Writer::SetAttr(const std::string& object_path, const std::string& key,
                       const std::string& value) {
  impl_->Guard(object_path + " attribute " + key, [&] {
    impl_->WithObject(object_path, [&](H5::H5Object& obj) { WriteStringAttr(obj, key, value); });
  });
}

void H5Writer::SetAttr(const std::string& object_path, const std::string& key, double value) {
  impl_->Guard(object_path + " attribute " + key, [&] {
    impl_->WithObject(object_path, [&](H5::H5Object& obj) {
      WriteNumericAttr(obj, key, H5::PredType::IEEE_F64LE, H5::PredType::NATIVE_DOUBLE, value);
    });
  });
}

void H5Writer::SetAttr(const std::string& object_path, const std::string& key,
                       std::int64_t value) {
  impl_->Guard(object_path + " attribute " + key, [&] {
    impl_->WithObject(object_path, [&](H5::H5Object& obj) {
      WriteNumericAttr(obj, key, H5::PredType::STD_I64LE, H5::PredType::NATIVE_INT64, value);
    });
  });
}

void H5Writer::SetAttrU64(const std::string& object_path, const std::string& key,
                          std::uint64_t value) {
  if (value <= static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    SetAttr(object_path, key, static_cast<std::int64_t>(value));
    return;
  }
  impl_->Guard(object_path + " attribute " + key, [&] {
    impl_->WithObject(object_path, [&](H5::H5Object& obj) {
      WriteNumericAttr(obj, key, H5::PredType::STD_U64LE, H5::PredType::NATIVE_UINT64, value);
    });
  });
}

void H5Writer::CreateGroup(const std::string& path) {
  impl_->Guard(path, [&] {
    const auto parts = SplitPath(path, impl_->name);
    impl_->EnsureGroups(parts, parts.size());
  });
}

void H5Writer::Commit() {
  impl_->Guard("commit", [&] { impl_->file.close(); });
  impl_->committed = true;
  impl_->out.Commit();
}

// ---------------------------------------------------------------------------------------------

struct H5Reader::Impl {
  fs::path path;
  std::string name;
  H5::H5File file;
  std::string format;
  int version = 0;

  [[noreturn]] void Fail(const std::string& record, const std::string& expected,
                         const std::string& got) const {
    throw InputError::At(name, record, expected, got);
  }

  // Runs `f` translating HDF5 failures (a damaged file) into InputError naming the object.
  template <typename F>
  auto Guard(const std::string& object, F&& f) const {
    try {
      return f();
    } catch (const H5::Exception& e) {
      Fail(object, "a readable HDF5 object", "an HDF5 error: " + DescribeH5(e));
    }
  }

  bool Exists(const std::vector<std::string>& parts) const { return PathExists(file, parts); }

  std::string ListText(const std::string& group) const {
    if (!Exists(SplitPath(group, name))) return "";
    const H5::Group g = file.openGroup(group);
    std::vector<std::string> names;
    for (hsize_t i = 0; i < g.getNumObjs(); ++i) names.push_back(g.getObjnameByIdx(i));
    std::sort(names.begin(), names.end());
    return fmt::format("{}", fmt::join(names, ", "));
  }

  H5::DataSet OpenDataSet(const std::string& path) const {
    const auto parts = SplitPath(path, name);
    const std::string full = JoinPath(parts, parts.size());
    if (parts.empty() || !Exists(parts)) {
      const std::string parent = JoinPath(parts, parts.empty() ? 0 : parts.size() - 1);
      Fail(full, "a dataset", fmt::format("none (present in {}: {})", parent, ListText(parent)));
    }
    if (file.childObjType(full) != H5O_TYPE_DATASET) Fail(full, "a dataset", "a group");
    return file.openDataSet(full);
  }

  // Group or dataset; throws InputError when absent.
  template <typename F>
  auto WithObject(const std::string& path, F&& f) const {
    const auto parts = SplitPath(path, name);
    const std::string full = JoinPath(parts, parts.size());
    if (!Exists(parts)) Fail(full, "a group or dataset", "none");
    if (parts.empty() || file.childObjType(full) == H5O_TYPE_GROUP) {
      H5::Group g = file.openGroup(full);
      return f(static_cast<H5::H5Object&>(g));
    }
    H5::DataSet ds = file.openDataSet(full);
    return f(static_cast<H5::H5Object&>(ds));
  }

  template <typename F>
  auto WithAttr(const std::string& object_path, const std::string& key, F&& f) const {
    const std::string record = Canonical(object_path, name) + " attribute '" + key + "'";
    return Guard(record, [&] {
      return WithObject(object_path, [&](H5::H5Object& obj) {
        if (!obj.attrExists(key)) Fail(record, "the attribute to be present", "none");
        H5::Attribute attr = obj.openAttribute(key);
        return f(attr, record);
      });
    });
  }

  std::string UnitsOf(const H5::DataSet& ds) const {
    if (!ds.attrExists("units")) return "";
    H5::Attribute attr = ds.openAttribute("units");
    if (attr.getTypeClass() != H5T_STRING) return "";
    auto values = ReadStringValues(attr.getStrType(), attr.getSpace(),
                                   [&](void* buf, const H5::DataType& t) { attr.read(t, buf); });
    return values.empty() ? "" : values[0];
  }

  void CheckUnits(const H5::DataSet& ds, const std::string& full,
                  const std::string& expected) const {
    if (expected.empty()) return;
    const std::string found = UnitsOf(ds);
    if (found != expected)
      Fail(full, fmt::format("units '{}'", expected),
           found.empty() ? "no units attribute" : fmt::format("units '{}'", found));
  }

  template <H5Element T>
  H5Array<T> Read(const std::string& path, const std::string& expected_units) const {
    const std::string full = Canonical(path, name);
    return Guard(full, [&] {
      H5::DataSet ds = OpenDataSet(full);
      const H5::DataType type = ds.getDataType();
      if (!Convertible<T>(type)) Fail(full, ExpectedTypeText<T>(), DescribeType(type));
      CheckUnits(ds, full, expected_units);
      const H5::DataSpace space = ds.getSpace();
      if (space.getSimpleExtentType() == H5S_NULL) Fail(full, "data", "an empty (null) dataspace");
      H5Array<T> out;
      out.dims = DimsOf(space);
      out.data.resize(static_cast<std::size_t>(Product(out.dims)));
      if (!out.data.empty()) ds.read(out.data.data(), NativeType<T>());
      return out;
    });
  }

  template <H5Element T>
  T ReadNumericAttr(H5::Attribute& attr, const std::string& record) const {
    const H5::DataType type = attr.getDataType();
    if (!Convertible<T>(type)) Fail(record, ExpectedTypeText<T>(), DescribeType(type));
    const auto count = attr.getSpace().getSimpleExtentNpoints();
    if (count != 1) Fail(record, "one value", fmt::format("{} values", count));
    T value{};
    attr.read(NativeType<T>(), &value);
    return value;
  }

  template <typename Scalar>
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> ReadMatrix(
      const std::string& path, Eigen::Index cols, const std::string& units) const {
    const H5Array<Scalar> a = Read<Scalar>(path, units);
    const std::string full = Canonical(path, name);
    if (a.dims.size() != 2) Fail(full, "a 2-D dataset (rows, cols)", "shape " + ShapeText(a.dims));
    if (cols >= 0 && a.dims[1] != static_cast<hsize_t>(cols))
      Fail(full, fmt::format("shape (N, {})", cols), "shape " + ShapeText(a.dims));
    using RowMajor = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    return Eigen::Map<const RowMajor>(a.data.data(), static_cast<Eigen::Index>(a.dims[0]),
                                      static_cast<Eigen::Index>(a.dims[1]));
  }
};

H5Reader::H5Reader(const fs::path& path, const std::string& expected_format,
                   int supported_version)
    : impl_(std::make_unique<Impl>()) {
  H5::Exception::dontPrint();
  Impl& m = *impl_;
  m.path = path;
  m.name = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(fmt::format("{}: cannot open: no such file", m.name));
  if (fs::is_directory(path, ec))
    throw IoError(fmt::format("{}: cannot open: is a directory", m.name));
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw IoError(fmt::format("{}: cannot open: {}", m.name, std::strerror(errno)));
  }
  bool is_hdf5 = false;
  try {
    is_hdf5 = H5::H5File::isHdf5(m.name);
  } catch (const H5::Exception&) {
    H5Eclear2(H5E_DEFAULT);
  }
  if (!is_hdf5)
    m.Fail("", fmt::format("an HDF5 file ({})", expected_format),
           fmt::format("no HDF5 signature ({} bytes; not HDF5, or empty)", fs::file_size(path, ec)));
  try {
    m.file = H5::H5File(m.name, H5F_ACC_RDONLY);
  } catch (const H5::Exception& e) {
    m.Fail("", "a complete HDF5 file", "a damaged or truncated file: " + DescribeH5(e));
  }
  H5::Group root = m.Guard("/", [&] { return m.file.openGroup("/"); });
  const bool has_format = m.Guard("/", [&] { return root.attrExists("format"); });
  if (!has_format)
    m.Fail("root attribute 'format'", fmt::format("'{}'", expected_format),
           "none (not a handpose file)");
  m.format = ReadAttrString("/", "format");
  if (m.format != expected_format)
    m.Fail("root attribute 'format'", fmt::format("'{}'", expected_format), input::Quote(m.format));
  const std::int64_t version = ReadAttrInt("/", "format_version");
  if (version < 1 || version > std::numeric_limits<int>::max())
    m.Fail("root attribute 'format_version'", "a version >= 1", std::to_string(version));
  if (version > supported_version)
    m.Fail("root attribute 'format_version'", fmt::format("version <= {}", supported_version),
           fmt::format("{}: written by a newer handpose; update handpose to read it", version));
  m.version = static_cast<int>(version);
}

H5Reader::~H5Reader() = default;
H5Reader::H5Reader(H5Reader&&) noexcept = default;
H5Reader& H5Reader::operator=(H5Reader&&) noexcept = default;

const fs::path& H5Reader::path() const { return impl_->path; }
const std::string& H5Reader::format() const { return impl_->format; }
int H5Reader::format_version() const { return impl_->version; }

bool H5Reader::Has(const std::string& name) const {
  return impl_->Guard(name, [&] { return impl_->Exists(SplitPath(name, impl_->name)); });
}

bool H5Reader::HasAttr(const std::string& object_path, const std::string& key) const {
  return impl_->Guard(object_path, [&] {
    if (!impl_->Exists(SplitPath(object_path, impl_->name))) return false;
    return impl_->WithObject(object_path, [&](H5::H5Object& obj) { return obj.attrExists(key); });
  });
}

std::vector<std::string> H5Reader::List(const std::string& group) const {
  const std::string full = Canonical(group, impl_->name);
  return impl_->Guard(full, [&] {
    const auto parts = SplitPath(full, impl_->name);
    if (!impl_->Exists(parts) ||
        (!parts.empty() && impl_->file.childObjType(full) != H5O_TYPE_GROUP))
      impl_->Fail(full, "a group", "none");
    const H5::Group g = impl_->file.openGroup(full);
    std::vector<std::string> names;
    for (hsize_t i = 0; i < g.getNumObjs(); ++i) names.push_back(g.getObjnameByIdx(i));
    std::sort(names.begin(), names.end());
    return names;
  });
}

H5Dims H5Reader::Dims(const std::string& name) const {
  return impl_->Guard(name, [&] { return DimsOf(impl_->OpenDataSet(name).getSpace()); });
}

std::string H5Reader::Units(const std::string& name) const {
  return impl_->Guard(name, [&] { return impl_->UnitsOf(impl_->OpenDataSet(name)); });
}

Eigen::MatrixXd H5Reader::ReadMatrixD(const std::string& name, Eigen::Index expected_cols,
                                      const std::string& expected_units) const {
  return impl_->ReadMatrix<double>(name, expected_cols, expected_units);
}
Eigen::MatrixXf H5Reader::ReadMatrixF(const std::string& name, Eigen::Index expected_cols,
                                      const std::string& expected_units) const {
  return impl_->ReadMatrix<float>(name, expected_cols, expected_units);
}
Eigen::MatrixXi H5Reader::ReadMatrixI(const std::string& name, Eigen::Index expected_cols,
                                      const std::string& expected_units) const {
  static_assert(std::is_same_v<int, std::int32_t>);
  return impl_->ReadMatrix<std::int32_t>(name, expected_cols, expected_units);
}

template <H5Element T>
std::vector<T> H5Reader::ReadVector(const std::string& name, std::int64_t expected_size,
                                    const std::string& expected_units) const {
  H5Array<T> a = impl_->Read<T>(name, expected_units);
  const std::string full = Canonical(name, impl_->name);
  if (a.dims.size() != 1) impl_->Fail(full, "a 1-D dataset", "shape " + ShapeText(a.dims));
  if (expected_size >= 0 && a.dims[0] != static_cast<hsize_t>(expected_size))
    impl_->Fail(full, fmt::format("shape ({},)", expected_size), "shape " + ShapeText(a.dims));
  return std::move(a.data);
}

double H5Reader::ReadScalar(const std::string& name, const std::string& expected_units) const {
  const H5Array<double> a = impl_->Read<double>(name, expected_units);
  if (!a.dims.empty())
    impl_->Fail(Canonical(name, impl_->name), "a scalar (shape ())", "shape " + ShapeText(a.dims));
  return a.data.at(0);
}

template <H5Element T>
H5Array<T> H5Reader::ReadArray(const std::string& name,
                               const std::vector<std::int64_t>& expected_dims,
                               const std::string& expected_units) const {
  H5Array<T> a = impl_->Read<T>(name, expected_units);
  if (expected_dims.empty()) return a;
  bool ok = expected_dims.size() == a.dims.size();
  for (std::size_t i = 0; ok && i < a.dims.size(); ++i)
    ok = expected_dims[i] < 0 || static_cast<hsize_t>(expected_dims[i]) == a.dims[i];
  if (!ok) {
    std::string text = "shape (";
    for (std::size_t i = 0; i < expected_dims.size(); ++i)
      text += (i ? ", " : "") + (expected_dims[i] < 0 ? std::string("any")
                                                      : std::to_string(expected_dims[i]));
    impl_->Fail(Canonical(name, impl_->name), text + (expected_dims.size() == 1 ? ",)" : ")"),
                "shape " + ShapeText(a.dims));
  }
  return a;
}

std::vector<std::string> H5Reader::ReadStrings(const std::string& name) const {
  const std::string full = Canonical(name, impl_->name);
  return impl_->Guard(full, [&] {
    H5::DataSet ds = impl_->OpenDataSet(full);
    if (ds.getTypeClass() != H5T_STRING)
      impl_->Fail(full, "a string dataset", DescribeType(ds.getDataType()));
    const H5::DataSpace space = ds.getSpace();
    if (space.getSimpleExtentNdims() != 1)
      impl_->Fail(full, "a 1-D string dataset", "shape " + ShapeText(DimsOf(space)));
    return ReadStringValues(ds.getStrType(), space,
                            [&](void* buf, const H5::DataType& t) { ds.read(buf, t); });
  });
}

std::string H5Reader::ReadAttrString(const std::string& object_path, const std::string& key) const {
  return impl_->WithAttr(object_path, key, [&](H5::Attribute& attr, const std::string& record) {
    if (attr.getTypeClass() != H5T_STRING)
      impl_->Fail(record, "a string", DescribeType(attr.getDataType()));
    const auto values = ReadStringValues(attr.getStrType(), attr.getSpace(),
                                         [&](void* buf, const H5::DataType& t) { attr.read(t, buf); });
    if (values.size() != 1)
      impl_->Fail(record, "one string", fmt::format("{} values", values.size()));
    return values[0];
  });
}

double H5Reader::ReadAttrDouble(const std::string& object_path, const std::string& key) const {
  return impl_->WithAttr(object_path, key, [&](H5::Attribute& attr, const std::string& record) {
    return impl_->ReadNumericAttr<double>(attr, record);
  });
}

std::int64_t H5Reader::ReadAttrInt(const std::string& object_path, const std::string& key) const {
  return impl_->WithAttr(object_path, key, [&](H5::Attribute& attr, const std::string& record) {
    return impl_->ReadNumericAttr<std::int64_t>(attr, record);
  });
}

Provenance H5Reader::ReadProvenance() const {
  const std::string g = "/provenance";
  if (!Has(g)) impl_->Fail(g, "a provenance group", "none");
  Provenance p;
  p.tool = ReadAttrString(g, "tool");
  p.tool_version = ReadAttrString(g, "tool_version");
  p.git_commit = ReadAttrString(g, "git_commit");
  p.command_line = ReadAttrString(g, "command_line");
  p.created_utc = ReadAttrString(g, "created_utc");
  p.seed = impl_->WithAttr(g, "seed", [&](H5::Attribute& attr, const std::string& record) {
    return impl_->ReadNumericAttr<std::uint64_t>(attr, record);
  });
  const std::string toml_path = g + "/config_toml";
  p.config_toml = impl_->Guard(toml_path, [&] {
    H5::DataSet ds = impl_->OpenDataSet(toml_path);
    if (ds.getTypeClass() != H5T_STRING)
      impl_->Fail(toml_path, "a string", DescribeType(ds.getDataType()));
    const auto values = ReadStringValues(
        ds.getStrType(), ds.getSpace(), [&](void* buf, const H5::DataType& t) { ds.read(buf, t); });
    if (values.size() != 1)
      impl_->Fail(toml_path, "one string", fmt::format("{} values", values.size()));
    return values[0];
  });
  const auto paths = ReadStrings(g + "/input_paths");
  const auto hashes = ReadStrings(g + "/input_sha256");
  if (paths.size() != hashes.size())
    impl_->Fail(g + "/input_sha256", fmt::format("{} hashes (one per input path)", paths.size()),
                std::to_string(hashes.size()));
  for (std::size_t i = 0; i < paths.size(); ++i) p.inputs.push_back({paths[i], hashes[i]});
  return p;
}

#define HANDPOSE_H5_INSTANTIATE(T)                                                              \
  template void H5Writer::WriteArray<T>(const std::string&, const T*, const H5Dims&,             \
                                        const std::string&);                                     \
  template std::vector<T> H5Reader::ReadVector<T>(const std::string&, std::int64_t,              \
                                                  const std::string&) const;                     \
  template H5Array<T> H5Reader::ReadArray<T>(const std::string&, const std::vector<std::int64_t>&, \
                                             const std::string&) const;
HANDPOSE_H5_INSTANTIATE(double)
HANDPOSE_H5_INSTANTIATE(float)
HANDPOSE_H5_INSTANTIATE(std::int8_t)
HANDPOSE_H5_INSTANTIATE(std::uint8_t)
HANDPOSE_H5_INSTANTIATE(std::int16_t)
HANDPOSE_H5_INSTANTIATE(std::uint16_t)
HANDPOSE_H5_INSTANTIATE(std::int32_t)
HANDPOSE_H5_INSTANTIATE(std::uint32_t)
HANDPOSE_H5_INSTANTIATE(std::int64_t)
HANDPOSE_H5_INSTANTIATE(std::uint64_t)
#undef HANDPOSE_H5_INSTANTIATE

}  // namespace handpose::io
