#include "handpose/io/npy.hpp"

#include <fmt/format.h>

#include <bit>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <limits>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/input_limits.hpp"

namespace handpose::io {
namespace {

constexpr std::string_view kMagic = "\x93NUMPY";

std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

// Returns the text after `'key':` in the header dict, or throws.
std::string_view ValueAfterKey(std::string_view header, std::string_view key, const std::string& name) {
  for (const char quote : {'\'', '"'}) {
    const std::string needle = fmt::format("{}{}{}", quote, key, quote);
    const auto pos = header.find(needle);
    if (pos == std::string_view::npos) continue;
    auto rest = header.substr(pos + needle.size());
    rest = Trim(rest);
    if (rest.empty() || rest.front() != ':') break;
    return Trim(rest.substr(1));
  }
  throw InputError::At(name, "header", fmt::format("a '{}' entry in the header dict", key),
                       input::Quote(header));
}

struct Dtype {
  char kind = 'f';   // f, i, u, b
  int size = 8;
  bool big_endian = false;
};

Dtype ParseDescr(const std::string& descr, const std::string& name) {
  const auto bad = [&] {
    return InputError::At(name, "header 'descr'",
                          "a numeric dtype such as '<f8', '<f4', '<i8', '|u1' or '|b1'", input::Quote(descr));
  };
  if (descr.size() < 3) throw bad();
  Dtype d;
  const char order = descr[0];
  if (order == '>') d.big_endian = true;
  else if (order == '<' || order == '|' || order == '=') d.big_endian = false;
  else throw bad();
  d.kind = descr[1];
  if (d.kind != 'f' && d.kind != 'i' && d.kind != 'u' && d.kind != 'b') throw bad();
  const std::string digits = descr.substr(2);
  if (digits == "1") d.size = 1;
  else if (digits == "2") d.size = 2;
  else if (digits == "4") d.size = 4;
  else if (digits == "8") d.size = 8;
  else throw bad();
  if (d.kind == 'f' && d.size < 4) throw bad();  // float16 is not supported
  if (d.kind == 'b' && d.size != 1) throw bad();
  return d;
}

template <typename T>
T LoadAs(const unsigned char* p, bool swap) {
  unsigned char buf[sizeof(T)];
  std::memcpy(buf, p, sizeof(T));
  const bool host_big = std::endian::native == std::endian::big;
  if (swap != host_big) {  // file order differs from host order
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(buf[i], buf[sizeof(T) - 1 - i]);
  }
  T v;
  std::memcpy(&v, buf, sizeof(T));
  return v;
}

double LoadElement(const unsigned char* p, const Dtype& d) {
  const bool be = d.big_endian;
  switch (d.kind) {
    case 'f':
      return d.size == 4 ? static_cast<double>(LoadAs<float>(p, be)) : LoadAs<double>(p, be);
    case 'b':
      return *p != 0 ? 1.0 : 0.0;
    case 'i':
      switch (d.size) {
        case 1: return static_cast<double>(static_cast<std::int8_t>(*p));
        case 2: return static_cast<double>(LoadAs<std::int16_t>(p, be));
        case 4: return static_cast<double>(LoadAs<std::int32_t>(p, be));
        default: return static_cast<double>(LoadAs<std::int64_t>(p, be));
      }
    default:
      switch (d.size) {
        case 1: return static_cast<double>(*p);
        case 2: return static_cast<double>(LoadAs<std::uint16_t>(p, be));
        case 4: return static_cast<double>(LoadAs<std::uint32_t>(p, be));
        default: return static_cast<double>(LoadAs<std::uint64_t>(p, be));
      }
  }
}

}  // namespace

NpyArray ParseNpy(std::string_view bytes, const std::string& name) {
  if (bytes.size() < 10 || bytes.substr(0, kMagic.size()) != kMagic) {
    throw InputError::At(name, "magic", "the NumPy magic string \\x93NUMPY", "a file that does not start with it");
  }
  NpyArray out;
  const auto* u = reinterpret_cast<const unsigned char*>(bytes.data());
  out.major_version = u[6];
  std::size_t header_len = 0;
  std::size_t header_start = 0;
  if (out.major_version == 1) {
    header_len = static_cast<std::size_t>(u[8]) | (static_cast<std::size_t>(u[9]) << 8);
    header_start = 10;
  } else if (out.major_version == 2 || out.major_version == 3) {
    if (bytes.size() < 12) throw InputError::At(name, "header", "a 4-byte header length", "end of file");
    header_len = static_cast<std::size_t>(u[8]) | (static_cast<std::size_t>(u[9]) << 8) |
                 (static_cast<std::size_t>(u[10]) << 16) | (static_cast<std::size_t>(u[11]) << 24);
    header_start = 12;
  } else {
    throw InputError::At(name, "version", "format version 1, 2 or 3", std::to_string(out.major_version));
  }
  if (header_start + header_len > bytes.size()) {
    throw InputError::At(name, "header", fmt::format("{} header bytes", header_len),
                         fmt::format("only {} bytes after the length field", bytes.size() - header_start));
  }
  const std::string_view header = bytes.substr(header_start, header_len);
  if (header.empty() || header.back() != '\n' || Trim(header).empty() || Trim(header).front() != '{') {
    throw InputError::At(name, "header", "a Python dict literal ending in a newline", input::Quote(header));
  }

  // descr
  auto v = ValueAfterKey(header, "descr", name);
  if (v.empty() || (v.front() != '\'' && v.front() != '"')) {
    throw InputError::At(name, "header 'descr'", "a quoted simple dtype (structured dtypes are not supported)",
                         input::Quote(v.substr(0, 40)));
  }
  const auto close = v.find(v.front(), 1);
  if (close == std::string_view::npos) throw InputError::At(name, "header 'descr'", "a closing quote", input::Quote(v));
  out.descr = std::string(v.substr(1, close - 1));
  const Dtype dtype = ParseDescr(out.descr, name);

  // fortran_order
  v = ValueAfterKey(header, "fortran_order", name);
  if (v.substr(0, 4) == "True") out.fortran_order = true;
  else if (v.substr(0, 5) == "False") out.fortran_order = false;
  else throw InputError::At(name, "header 'fortran_order'", "True or False", input::Quote(v.substr(0, 10)));

  // shape
  v = ValueAfterKey(header, "shape", name);
  if (v.empty() || v.front() != '(') throw InputError::At(name, "header 'shape'", "a tuple", input::Quote(v.substr(0, 20)));
  const auto rparen = v.find(')');
  if (rparen == std::string_view::npos) throw InputError::At(name, "header 'shape'", "a closing ')'", std::string(v));
  std::string_view dims = v.substr(1, rparen - 1);
  std::size_t count = 1;
  while (!Trim(dims).empty()) {
    const auto comma = dims.find(',');
    const std::string_view tok = Trim(dims.substr(0, comma));
    dims = comma == std::string_view::npos ? std::string_view{} : dims.substr(comma + 1);
    if (tok.empty()) continue;
    std::size_t dim = 0;
    for (const char c : tok) {
      if (!std::isdigit(static_cast<unsigned char>(c))) {
        throw InputError::At(name, "header 'shape'", "non-negative integers", input::Quote(tok));
      }
      dim = dim * 10 + static_cast<std::size_t>(c - '0');
      if (dim > (std::numeric_limits<std::size_t>::max() >> 8)) {
        throw InputError::At(name, "header 'shape'", "a plausible dimension", input::Quote(tok));
      }
    }
    out.shape.push_back(dim);
    if (dim != 0 && count > std::numeric_limits<std::size_t>::max() / 16 / dim) {
      throw InputError::At(name, "header 'shape'", "a plausible element count", input::Quote(v.substr(0, rparen + 1)));
    }
    count *= dim;
  }

  const std::size_t data_start = header_start + header_len;
  const std::size_t expected = count * static_cast<std::size_t>(dtype.size);
  const std::size_t have = bytes.size() - data_start;
  if (have != expected) {
    throw InputError::At(name, "data",
                         fmt::format("{} bytes for shape {} of {}", expected,
                                     input::Cut(v.substr(0, rparen + 1)), input::Cut(out.descr)),
                         fmt::format("{} bytes", have));
  }
  out.values.resize(count);
  const unsigned char* data = u + data_start;
  if (!out.fortran_order || out.shape.size() < 2) {
    for (std::size_t i = 0; i < count; ++i) out.values[i] = LoadElement(data + i * dtype.size, dtype);
  } else {
    // Fortran order: the first index varies fastest. Walk the C-order index and
    // compute the matching Fortran offset.
    const std::size_t nd = out.shape.size();
    std::vector<std::size_t> idx(nd, 0);
    for (std::size_t c = 0; c < count; ++c) {
      std::size_t f = 0;
      std::size_t stride = 1;
      for (std::size_t k = 0; k < nd; ++k) {
        f += idx[k] * stride;
        stride *= out.shape[k];
      }
      out.values[c] = LoadElement(data + f * dtype.size, dtype);
      for (std::size_t k = nd; k-- > 0;) {
        if (++idx[k] < out.shape[k]) break;
        idx[k] = 0;
      }
    }
  }
  return out;
}

NpyArray ReadNpy(const std::filesystem::path& path) {
  const std::string bytes = ReadFile(path);
  return ParseNpy(bytes, path.string());
}

}  // namespace handpose::io
