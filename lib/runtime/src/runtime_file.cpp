#include "handpose/runtime/runtime_file.hpp"

#include <array>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

namespace handpose::runtime {

const char* StatusName(Status status) {
  switch (status) {
    case Status::kOk: return "ok";
    case Status::kNoContacts: return "no contacts";
    case Status::kInvalidArgument: return "invalid argument";
    case Status::kIo: return "i/o error";
    case Status::kFormat: return "malformed file";
    case Status::kTruncated: return "truncated file";
    case Status::kVersion: return "unsupported format version";
    case Status::kChecksum: return "checksum mismatch";
    case Status::kInput: return "invalid input";
    case Status::kKind: return "wrong model kind";
    case Status::kInternal: return "internal error";
  }
  return "unknown status";
}

std::uint64_t Record::num_elements() const {
  std::uint64_t n = 1;
  for (std::uint64_t d : shape) n *= d;
  return n;
}

namespace {

const std::array<std::uint32_t, 256>& CrcTable() {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  return table;
}

std::size_t ElementBytes(DType t) {
  switch (t) {
    case DType::kF64: return 8;
    case DType::kF32: return 4;
    case DType::kI64: return 8;
    case DType::kU8: return 1;
    case DType::kStrings: return 0;
  }
  return 0;
}

const char* DTypeName(DType t) {
  switch (t) {
    case DType::kF64: return "f64";
    case DType::kF32: return "f32";
    case DType::kI64: return "i64";
    case DType::kU8: return "u8";
    case DType::kStrings: return "strings";
  }
  return "?";
}

class Writer {
 public:
  void U32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<unsigned char>(v >> (8 * i)));
  }
  void U64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<unsigned char>(v >> (8 * i)));
  }
  void Bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    out.insert(out.end(), b, b + n);
  }
  std::vector<unsigned char> out;
};

class Reader {
 public:
  Reader(const unsigned char* data, std::size_t size, const std::string& source)
      : data_(data), size_(size), source_(source) {}
  void Need(std::size_t n, const std::string& what) const {
    if (n > size_ - pos_)
      throw RuntimeError(Status::kTruncated, source_ + ": " + what + ": expected " + std::to_string(n) +
                                                 " more bytes at offset " + std::to_string(pos_) + ", got " +
                                                 std::to_string(size_ - pos_));
  }
  std::uint32_t U32(const std::string& what) {
    Need(4, what);
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(data_[pos_ + i]) << (8 * i);
    pos_ += 4;
    return v;
  }
  std::uint64_t U64(const std::string& what) {
    Need(8, what);
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(data_[pos_ + i]) << (8 * i);
    pos_ += 8;
    return v;
  }
  const unsigned char* Take(std::size_t n, const std::string& what) {
    Need(n, what);
    const unsigned char* p = data_ + pos_;
    pos_ += n;
    return p;
  }
  std::size_t pos() const { return pos_; }
  std::size_t remaining() const { return size_ - pos_; }

 private:
  const unsigned char* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
  const std::string& source_;
};

template <typename T>
void DecodeLe(const unsigned char* p, std::size_t n, std::vector<T>* out) {
  out->resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t bits = 0;
    for (std::size_t b = 0; b < sizeof(T); ++b) bits |= static_cast<std::uint64_t>(p[i * sizeof(T) + b]) << (8 * b);
    if constexpr (sizeof(T) == 8) {
      std::memcpy(&(*out)[i], &bits, 8);
    } else if constexpr (sizeof(T) == 4) {
      const auto b32 = static_cast<std::uint32_t>(bits);
      std::memcpy(&(*out)[i], &b32, 4);
    } else {
      (*out)[i] = static_cast<T>(bits);
    }
  }
}

template <typename T>
void EncodeLe(const std::vector<T>& v, Writer* w) {
  for (const T& x : v) {
    std::uint64_t bits = 0;
    if constexpr (sizeof(T) == 8) {
      std::memcpy(&bits, &x, 8);
      w->U64(bits);
    } else if constexpr (sizeof(T) == 4) {
      std::uint32_t b32 = 0;
      std::memcpy(&b32, &x, 4);
      w->U32(b32);
    } else {
      w->out.push_back(static_cast<unsigned char>(x));
    }
  }
}

std::string ShapeString(const std::vector<std::uint64_t>& shape) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + (shape[i] ? std::to_string(shape[i]) : "any");
  return s + ")";
}

void CheckShape(const std::string& name, std::size_t count, const std::vector<std::uint64_t>& shape) {
  std::uint64_t n = 1;
  for (std::uint64_t d : shape) n *= d;
  if (n != count)
    throw RuntimeError(Status::kInvalidArgument, "record " + name + ": " + std::to_string(count) +
                                                     " values do not fill shape " + ShapeString(shape));
}

}  // namespace

std::uint32_t Crc32(const unsigned char* data, std::size_t size, std::uint32_t crc) {
  const auto& t = CrcTable();
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) crc = t[(crc ^ data[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

const Record& RuntimeFile::Get(const std::string& name, DType dtype, const std::vector<std::uint64_t>& shape) const {
  const auto it = records.find(name);
  if (it == records.end()) throw RuntimeError(Status::kFormat, source + ": record " + name + ": expected it, got none");
  const Record& r = it->second;
  if (r.dtype != dtype)
    throw RuntimeError(Status::kFormat, source + ": record " + name + ": expected dtype " + DTypeName(dtype) +
                                            ", got " + DTypeName(r.dtype));
  bool ok = r.shape.size() == shape.size();
  for (std::size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] == 0 || shape[i] == r.shape[i];
  if (!ok)
    throw RuntimeError(Status::kFormat, source + ": record " + name + ": expected shape " + ShapeString(shape) +
                                            ", got " + ShapeString(r.shape));
  return r;
}

void RuntimeFile::Put(const std::string& name, std::vector<double> v, std::vector<std::uint64_t> shape) {
  CheckShape(name, v.size(), shape);
  Record r;
  r.dtype = DType::kF64;
  r.shape = std::move(shape);
  r.f64 = std::move(v);
  records[name] = std::move(r);
}
void RuntimeFile::Put(const std::string& name, std::vector<float> v, std::vector<std::uint64_t> shape) {
  CheckShape(name, v.size(), shape);
  Record r;
  r.dtype = DType::kF32;
  r.shape = std::move(shape);
  r.f32 = std::move(v);
  records[name] = std::move(r);
}
void RuntimeFile::Put(const std::string& name, std::vector<std::int64_t> v, std::vector<std::uint64_t> shape) {
  CheckShape(name, v.size(), shape);
  Record r;
  r.dtype = DType::kI64;
  r.shape = std::move(shape);
  r.i64 = std::move(v);
  records[name] = std::move(r);
}
void RuntimeFile::Put(const std::string& name, std::vector<std::uint8_t> v, std::vector<std::uint64_t> shape) {
  CheckShape(name, v.size(), shape);
  Record r;
  r.dtype = DType::kU8;
  r.shape = std::move(shape);
  r.u8 = std::move(v);
  records[name] = std::move(r);
}
void RuntimeFile::Put(const std::string& name, std::vector<std::string> v) {
  Record r;
  r.dtype = DType::kStrings;
  r.shape = {v.size()};
  r.strings = std::move(v);
  records[name] = std::move(r);
}

std::vector<unsigned char> Serialize(const RuntimeFile& file) {
  Writer body;
  for (const auto& [name, r] : file.records) {
    body.U32(static_cast<std::uint32_t>(name.size()));
    body.Bytes(name.data(), name.size());
    body.U32(static_cast<std::uint32_t>(r.dtype));
    body.U32(static_cast<std::uint32_t>(r.shape.size()));
    for (std::uint64_t d : r.shape) body.U64(d);
    Writer data;
    switch (r.dtype) {
      case DType::kF64: EncodeLe(r.f64, &data); break;
      case DType::kF32: EncodeLe(r.f32, &data); break;
      case DType::kI64: EncodeLe(r.i64, &data); break;
      case DType::kU8: EncodeLe(r.u8, &data); break;
      case DType::kStrings:
        for (const std::string& s : r.strings) {
          data.U32(static_cast<std::uint32_t>(s.size()));
          data.Bytes(s.data(), s.size());
        }
        break;
    }
    body.U64(data.out.size());
    body.Bytes(data.out.data(), data.out.size());
  }
  Writer head;
  head.Bytes(kMagic, sizeof(kMagic));
  head.U32(file.version);
  head.U32(static_cast<std::uint32_t>(file.kind));
  head.U64(body.out.size());
  head.U32(static_cast<std::uint32_t>(file.records.size()));
  // The CRC covers the header up to here and the whole payload.
  std::uint32_t crc = Crc32(head.out.data(), head.out.size());
  crc = Crc32(body.out.data(), body.out.size(), crc);
  head.U32(crc);
  head.Bytes(body.out.data(), body.out.size());
  return std::move(head.out);
}

RuntimeFile Parse(const unsigned char* data, std::size_t size, const std::string& source) {
  if (data == nullptr && size != 0) throw RuntimeError(Status::kInvalidArgument, source + ": null buffer");
  RuntimeFile file;
  file.source = source;
  Reader r(data, size, source);
  if (size < sizeof(kMagic) || std::memcmp(data, kMagic, sizeof(kMagic)) != 0)
    throw RuntimeError(Status::kFormat, source + ": expected the handpose runtime magic \\x89HPRT\\r\\n\\x1a, got " +
                                            (size < sizeof(kMagic) ? "a file of " + std::to_string(size) + " bytes"
                                                                   : std::string("other bytes")));
  r.Take(sizeof(kMagic), "magic");
  file.version = r.U32("header: format version");
  if (file.version == 0 || file.version > kFormatVersion)
    throw RuntimeError(Status::kVersion, source + ": expected format version 1.." + std::to_string(kFormatVersion) +
                                             ", got " + std::to_string(file.version) +
                                             " (written by a newer handpose-export?)");
  const std::uint32_t kind = r.U32("header: kind");
  if (kind != static_cast<std::uint32_t>(ModelKind::kEstimation) &&
      kind != static_cast<std::uint32_t>(ModelKind::kGraspPrediction))
    throw RuntimeError(Status::kFormat, source + ": header: expected kind 1 (estimation) or 2 (grasp prediction), got " +
                                            std::to_string(kind));
  file.kind = static_cast<ModelKind>(kind);
  const std::uint64_t payload = r.U64("header: payload size");
  const std::uint32_t count = r.U32("header: record count");
  const std::uint32_t stored_crc = r.U32("header: crc32");
  if (payload != r.remaining())
    throw RuntimeError(payload > r.remaining() ? Status::kTruncated : Status::kFormat,
                       source + ": header: expected " + std::to_string(payload) + " payload bytes, got " +
                           std::to_string(r.remaining()));
  std::uint32_t crc = Crc32(data, kHeaderBytes - 4);
  crc = Crc32(data + kHeaderBytes, static_cast<std::size_t>(payload), crc);
  if (crc != stored_crc) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), ": expected crc32 %08x (stored), got %08x", stored_crc, crc);
    throw RuntimeError(Status::kChecksum, source + buf);
  }
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::string where = "record " + std::to_string(i);
    const std::uint32_t name_len = r.U32(where + ": name length");
    if (name_len == 0 || name_len > 256)
      throw RuntimeError(Status::kFormat, source + ": " + where + ": expected a name of 1..256 bytes, got " +
                                              std::to_string(name_len));
    const unsigned char* name_p = r.Take(name_len, where + ": name");
    std::string name(reinterpret_cast<const char*>(name_p), name_len);
    const std::string rwhere = "record " + name;
    Record rec;
    const std::uint32_t dtype = r.U32(rwhere + ": dtype");
    if (dtype < 1 || dtype > 5)
      throw RuntimeError(Status::kFormat, source + ": " + rwhere + ": expected dtype 1..5, got " + std::to_string(dtype));
    rec.dtype = static_cast<DType>(dtype);
    const std::uint32_t ndim = r.U32(rwhere + ": ndim");
    if (ndim > 4) throw RuntimeError(Status::kFormat, source + ": " + rwhere + ": expected ndim <= 4, got " + std::to_string(ndim));
    std::uint64_t n = 1;
    for (std::uint32_t d = 0; d < ndim; ++d) {
      const std::uint64_t dim = r.U64(rwhere + ": shape");
      if (dim != 0 && n > std::numeric_limits<std::uint32_t>::max() / dim)
        throw RuntimeError(Status::kFormat, source + ": " + rwhere + ": shape too large");
      n *= dim;
      rec.shape.push_back(dim);
    }
    if (rec.dtype == DType::kStrings && ndim != 1)
      throw RuntimeError(Status::kFormat, source + ": " + rwhere + ": expected a 1-D string list, got ndim " + std::to_string(ndim));
    const std::uint64_t bytes = r.U64(rwhere + ": data size");
    if (bytes > r.remaining())
      throw RuntimeError(Status::kTruncated, source + ": " + rwhere + ": expected " + std::to_string(bytes) +
                                                 " data bytes, got " + std::to_string(r.remaining()));
    const unsigned char* p = r.Take(static_cast<std::size_t>(bytes), rwhere + ": data");
    if (rec.dtype != DType::kStrings) {
      const std::uint64_t expect = n * ElementBytes(rec.dtype);
      if (bytes != expect)
        throw RuntimeError(Status::kFormat, source + ": " + rwhere + ": expected " + std::to_string(expect) +
                                                " data bytes for shape " + ShapeString(rec.shape) + ", got " +
                                                std::to_string(bytes));
    }
    switch (rec.dtype) {
      case DType::kF64: DecodeLe(p, n, &rec.f64); break;
      case DType::kF32: DecodeLe(p, n, &rec.f32); break;
      case DType::kI64: DecodeLe(p, n, &rec.i64); break;
      case DType::kU8: rec.u8.assign(p, p + n); break;
      case DType::kStrings: {
        Reader s(p, static_cast<std::size_t>(bytes), source);
        for (std::uint64_t k = 0; k < n; ++k) {
          const std::uint32_t len = s.U32(rwhere + ": string length");
          const unsigned char* sp = s.Take(len, rwhere + ": string");
          rec.strings.emplace_back(reinterpret_cast<const char*>(sp), len);
        }
        if (s.remaining() != 0)
          throw RuntimeError(Status::kFormat, source + ": " + rwhere + ": " + std::to_string(s.remaining()) +
                                                  " bytes after the last string");
        break;
      }
    }
    if (!file.records.emplace(name, std::move(rec)).second)
      throw RuntimeError(Status::kFormat, source + ": " + rwhere + ": expected unique record names, got a duplicate");
  }
  if (r.remaining() != 0)
    throw RuntimeError(Status::kFormat, source + ": " + std::to_string(r.remaining()) + " bytes after the last of " +
                                            std::to_string(count) + " records");
  return file;
}

RuntimeFile ReadRuntimeFile(const std::string& path) {
  // A directory opens as a stream whose first read throws a libstdc++ error without the path.
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw RuntimeError(Status::kIo, path + ": is a directory, expected a model file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw RuntimeError(Status::kIo, path + ": cannot open for reading");
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw RuntimeError(Status::kIo, path + ": read failed");
  return Parse(bytes.data(), bytes.size(), path);
}

void WriteRuntimeFile(const std::string& path, const RuntimeFile& file) {
  const std::vector<unsigned char> bytes = Serialize(file);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw RuntimeError(Status::kIo, tmp + ": cannot open for writing");
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw RuntimeError(Status::kIo, tmp + ": write failed (disk full?)");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw RuntimeError(Status::kIo, path + ": cannot rename the temporary file into place");
  }
}

}  // namespace handpose::runtime
