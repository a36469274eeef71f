// C3D reader/writer. Every byte access is bounds-checked through ByteView so a
// malformed file ends in an InputError that names the header word, parameter or
// frame being read, never in an out-of-bounds read.
#include "handpose/mocap/c3d.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <set>

#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/unique_names.hpp"
#include "handpose/core/units.hpp"
#include "handpose/core/input_limits.hpp"
#include "subject_prefix.hpp"

namespace handpose::io {
namespace {

constexpr std::size_t kBlock = 512;

enum class Processor { kIntel, kDec, kMips };

std::string Upper(std::string s) {
  for (auto& ch : s) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  return s;
}

std::string Trim(std::string_view s) {
  std::size_t b = 0;
  std::size_t e = s.size();
  auto blank = [](char ch) { return ch == ' ' || ch == '\0' || ch == '\t' || ch == '\r' || ch == '\n'; };
  while (b < e && blank(s[b])) ++b;
  while (e > b && blank(s[e - 1])) --e;
  return std::string(s.substr(b, e - b));
}

// Printable form of bytes from a possibly corrupt file, for error messages.
std::string Printable(std::string_view s) {
  std::string out;
  for (char ch : s) out += std::isprint(static_cast<unsigned char>(ch)) ? ch : '?';
  return out;
}

class ByteView {
 public:
  ByteView(const std::string& data, std::size_t base, std::string file)
      : data_(data), base_(base), file_(std::move(file)) {}

  std::size_t size() const { return data_.size() - base_; }
  const std::string& file() const { return file_; }
  void set_processor(Processor p) { processor_ = p; }
  Processor processor() const { return processor_; }

  void Need(std::size_t offset, std::size_t n, const std::string& record) const {
    if (offset > size() || n > size() - offset)
      throw InputError::At(file_, record, fmt::format("{} bytes at byte offset {}", n, offset),
                           fmt::format("the file ends at byte {}", size()));
  }
  std::uint8_t U8(std::size_t off, const std::string& record) const {
    Need(off, 1, record);
    return static_cast<std::uint8_t>(data_[base_ + off]);
  }
  std::int8_t I8(std::size_t off, const std::string& record) const {
    return static_cast<std::int8_t>(U8(off, record));
  }
  std::uint16_t U16(std::size_t off, const std::string& record) const {
    Need(off, 2, record);
    const auto b0 = static_cast<std::uint16_t>(static_cast<std::uint8_t>(data_[base_ + off]));
    const auto b1 = static_cast<std::uint16_t>(static_cast<std::uint8_t>(data_[base_ + off + 1]));
    return processor_ == Processor::kMips ? static_cast<std::uint16_t>((b0 << 8) | b1)
                                          : static_cast<std::uint16_t>((b1 << 8) | b0);
  }
  std::int16_t I16(std::size_t off, const std::string& record) const {
    return static_cast<std::int16_t>(U16(off, record));
  }
  // IEEE single (Intel little-endian, MIPS big-endian) or VAX F-float (DEC).
  double Real(std::size_t off, const std::string& record) const {
    Need(off, 4, record);
    std::uint8_t b[4];
    std::memcpy(b, data_.data() + base_ + off, 4);
    if (processor_ == Processor::kDec) {
      // VAX F: the first little-endian 16-bit word holds sign, 8-bit exponent
      // (bias 128) and the top 7 mantissa bits of 0.1fff...; the second word the rest.
      const std::uint32_t hi = static_cast<std::uint32_t>(b[0]) | (static_cast<std::uint32_t>(b[1]) << 8);
      const std::uint32_t lo = static_cast<std::uint32_t>(b[2]) | (static_cast<std::uint32_t>(b[3]) << 8);
      const std::uint32_t bits = (hi << 16) | lo;
      const bool negative = (bits >> 31) != 0;
      const int exponent = static_cast<int>((bits >> 23) & 0xffu);
      const std::uint32_t mantissa = bits & 0x7fffffu;
      if (exponent == 0) return negative ? kNaN : 0.0;  // sign+zero exponent: VAX "reserved operand"
      const double value = std::ldexp(1.0 + static_cast<double>(mantissa) / 8388608.0, exponent - 129);
      return negative ? -value : value;
    }
    std::uint32_t bits = 0;
    if (processor_ == Processor::kMips)
      bits = (static_cast<std::uint32_t>(b[0]) << 24) | (static_cast<std::uint32_t>(b[1]) << 16) |
             (static_cast<std::uint32_t>(b[2]) << 8) | b[3];
    else
      bits = (static_cast<std::uint32_t>(b[3]) << 24) | (static_cast<std::uint32_t>(b[2]) << 16) |
             (static_cast<std::uint32_t>(b[1]) << 8) | b[0];
    return static_cast<double>(std::bit_cast<float>(bits));
  }
  std::string_view Chars(std::size_t off, std::size_t n, const std::string& record) const {
    Need(off, n, record);
    return std::string_view(data_).substr(base_ + off, n);
  }

 private:
  const std::string& data_;
  std::size_t base_;
  std::string file_;
  Processor processor_ = Processor::kIntel;
};

struct Param {
  std::string key;  // "GROUP:NAME"
  std::int8_t type = 0;
  std::vector<std::size_t> dims;
  std::size_t data_off = 0;
  std::size_t count = 0;  // number of elements (product of dims)
};

class ParamTable {
 public:
  explicit ParamTable(const ByteView& bytes) : bytes_(bytes) {}

  void Parse(std::size_t section_off, std::size_t section_end, std::size_t hard_limit, RepairLog& repairs);

  const Param* Find(const std::string& key) const {
    auto it = params_.find(key);
    return it == params_.end() ? nullptr : &it->second;
  }
  std::vector<std::string> Strings(const std::string& key) const {
    const Param* p = Find(key);
    if (!p) return {};
    if (p->type != -1)
      throw InputError::At(bytes_.file(), "parameter " + key, "a character parameter (type -1)",
                           fmt::format("type {}", p->type));
    std::vector<std::string> out;
    if (p->dims.empty()) {
      out.push_back(Trim(bytes_.Chars(p->data_off, p->count, "parameter " + key)));
      return out;
    }
    const std::size_t len = p->dims[0];
    const std::size_t n = len == 0 ? 0 : p->count / len;
    for (std::size_t i = 0; i < n; ++i)
      out.push_back(Trim(bytes_.Chars(p->data_off + i * len, len, "parameter " + key)));
    return out;
  }
  std::vector<double> Numbers(const std::string& key) const {
    const Param* p = Find(key);
    if (!p) return {};
    std::vector<double> out;
    const std::string rec = "parameter " + key;
    for (std::size_t i = 0; i < p->count; ++i) {
      switch (p->type) {
        case 1: out.push_back(bytes_.U8(p->data_off + i, rec)); break;
        case 2: out.push_back(bytes_.I16(p->data_off + 2 * i, rec)); break;
        case 4: out.push_back(bytes_.Real(p->data_off + 4 * i, rec)); break;
        default:
          throw InputError::At(bytes_.file(), rec, "a numeric parameter (type 1, 2 or 4)",
                               fmt::format("type {}", p->type));
      }
    }
    return out;
  }
  std::optional<double> Number(const std::string& key) const {
    auto v = Numbers(key);
    if (v.empty()) return std::nullopt;
    return v[0];
  }
  // 16-bit counts written as signed words by many writers: reinterpret as unsigned.
  std::optional<std::int64_t> Count(const std::string& key) const {
    const Param* p = Find(key);
    if (!p) return std::nullopt;
    auto v = Number(key);
    if (!v || !std::isfinite(*v)) return std::nullopt;
    if (p->type == 2 && *v < 0) return static_cast<std::int64_t>(*v) + 65536;
    if (*v < 0 || *v > 1e12) return std::nullopt;
    return static_cast<std::int64_t>(std::llround(*v));
  }

 private:
  const ByteView& bytes_;
  std::map<std::string, Param> params_;
};

void ParamTable::Parse(std::size_t section_off, std::size_t section_end, std::size_t hard_limit,
                       RepairLog& repairs) {
  std::map<int, std::string> group_names;
  std::vector<std::pair<int, Param>> pending;  // group id, param with key = NAME only
  std::size_t pos = section_off + 4;
  bool beyond = false;
  std::string previous = "parameter section header";
  while (true) {
    if (pos >= hard_limit) {
      // The chain ran into the data (or file end) without a terminator.
      repairs.Add("c3d.parameter_chain_unterminated");
      break;
    }
    const std::string where = "parameter record at byte " + std::to_string(pos) + " (after " + previous + ")";
    const int nchar = std::abs(static_cast<int>(bytes_.I8(pos, where)));
    if (nchar == 0) break;
    const int id = bytes_.I8(pos + 1, where);
    if (id == 0) break;  // id 0 is not valid; writers pad the section with zeros.
    const std::string name = Upper(std::string(bytes_.Chars(pos + 2, static_cast<std::size_t>(nchar), where)));
    const std::size_t offset_pos = pos + 2 + static_cast<std::size_t>(nchar);
    const int offset = bytes_.I16(offset_pos, where);
    const std::string record = (id < 0 ? "group " : "parameter ") +
                               (id > 0 && group_names.count(id) ? group_names[id] + ":" : std::string()) +
                               Printable(name);
    std::size_t next = 0;
    if (offset != 0) {
      if (offset < 2)
        throw InputError::At(bytes_.file(), record, "an 'offset to next' of at least 2 (records go forward)",
                             std::to_string(offset));
      next = offset_pos + static_cast<std::size_t>(offset);
      if (next > bytes_.size())
        throw InputError::At(bytes_.file(), record,
                             fmt::format("an 'offset to next' inside the file ({} bytes)", bytes_.size()),
                             fmt::format("{} (next record at byte {})", offset, next));
    }
    const std::size_t record_end = offset != 0 ? next : hard_limit;
    if (pos >= section_end && !beyond) {
      beyond = true;  // e.g. BTK's parameterOverflow.c3d
    }
    if (beyond) repairs.Add("c3d.parameter_beyond_section");
    if (id < 0) {
      group_names[-id] = name;
    } else {
      Param p;
      p.key = name;
      std::size_t q = offset_pos + 2;
      p.type = bytes_.I8(q, record);
      const std::size_t nd = bytes_.U8(q + 1, record);
      if (p.type != -1 && p.type != 1 && p.type != 2 && p.type != 4)
        throw InputError::At(bytes_.file(), record, "data type -1, 1, 2 or 4", std::to_string(p.type));
      std::size_t count = 1;
      for (std::size_t d = 0; d < nd; ++d) {
        const std::size_t dim = bytes_.U8(q + 2 + d, record);
        p.dims.push_back(dim);
        count *= dim;
        if (count > bytes_.size())  // also keeps the product from overflowing
          throw InputError::At(bytes_.file(), record, "dimensions whose product fits in the file",
                               fmt::format("more than {} elements", bytes_.size()));
      }
      p.count = count;
      p.data_off = q + 2 + nd;
      const std::size_t data_len = count * static_cast<std::size_t>(std::abs(p.type));
      if (p.data_off + data_len > record_end)
        throw InputError::At(bytes_.file(), record,
                             fmt::format("{} data bytes before the next record at byte {}", data_len, record_end),
                             fmt::format("only {}", record_end > p.data_off ? record_end - p.data_off : 0));
      bytes_.Need(p.data_off, data_len, record);
      pending.emplace_back(id, std::move(p));
    }
    previous = record;
    if (offset == 0) break;
    if (next >= hard_limit) {
      repairs.Add("c3d.parameter_chain_unterminated");
      break;
    }
    pos = next;
  }
  for (auto& [id, p] : pending) {
    auto it = group_names.find(id);
    const std::string group = it == group_names.end() ? fmt::format("GROUP{}", id) : it->second;
    if (it == group_names.end()) repairs.Add("c3d.parameter_without_group");
    p.key = group + ":" + p.key;
    params_[p.key] = p;  // a later duplicate wins, as in most readers
  }
}

double LengthUnitToMm(const std::string& unit_raw, bool* known) {
  const std::string unit = Upper(Trim(unit_raw));
  *known = true;
  if (unit == "MM") return 1.0;
  if (unit == "CM") return kMmPerCm;
  if (unit == "M") return 1000.0;
  if (unit == "IN" || unit == "INCH" || unit == "INCHES") return kMmPerInch;
  *known = false;
  return 1.0;
}


std::string StripPrefix(const std::string& label, const std::string& prefix) {
  if (!prefix.empty() && label.rfind(prefix, 0) == 0) return label.substr(prefix.size());
  return label;
}

// Some exporters prepend empty 512-byte blocks; pointers then count from the header. Returns
// the byte offset of the header block.
std::size_t SkipLeadingZeroBlocks(const std::string& data, const std::string& file, RepairLog& repairs) {
  std::size_t base = 0;
  auto all_zero = [&](std::size_t off) {
    const std::size_t n = std::min(kBlock, data.size() - off);
    return std::all_of(data.begin() + static_cast<std::ptrdiff_t>(off),
                       data.begin() + static_cast<std::ptrdiff_t>(off + n), [](char ch) { return ch == 0; });
  };
  while (base + kBlock <= data.size() && all_zero(base)) base += kBlock;
  if (base > 0) {
    if (base + kBlock > data.size())
      throw InputError::At(file, "header", "a C3D header block", "only zero bytes");
    repairs.Add("c3d.leading_zero_blocks", static_cast<std::int64_t>(base / kBlock));
  }
  return base;
}

// The header block's words, as written; the parameters may override some of them.
struct C3dHeader {
  std::size_t param_off = 0;     // byte offset of the parameter section
  std::size_t param_blocks = 0;  // the parameter section's length in blocks, as it says
  int num_points = 0;
  int analog_words = 0;  // analog words per point frame
  int first_frame = 0;   // 1-based
  int last_frame = 0;
  double scale = 0;  // negative: float storage
  std::size_t data_start_block = 0;
  int analog_per_frame = 0;  // analog samples per point frame
  double rate_hz = 0;
};

// Reads the header block and the parameter section's processor byte, which sets the byte order
// of everything after it.
C3dHeader ReadHeader(ByteView& bytes) {
  const std::string& file = bytes.file();
  bytes.Need(0, kBlock, "header block");
  const std::uint8_t key = bytes.U8(1, "header");
  if (key != 0x50)
    throw InputError::At(file, "header word 1, byte 2 (C3D key)", "0x50", fmt::format("0x{:02x}", key));
  const std::uint8_t param_block = bytes.U8(0, "header");
  if (param_block == 0)
    throw InputError::At(file, "header word 1, byte 1 (parameter block pointer)", "a block number >= 1", "0");
  C3dHeader header;
  header.param_off = (param_block - 1) * kBlock;
  if (header.param_off + 4 > bytes.size())
    throw InputError::At(file, "header word 1, byte 1 (parameter block pointer)",
                         fmt::format("a block inside the file ({} blocks)", bytes.size() / kBlock),
                         fmt::format("block {}", param_block));
  const std::uint8_t proc_byte = bytes.U8(header.param_off + 3, "parameter section header");
  switch (proc_byte) {
    case 84: bytes.set_processor(Processor::kIntel); break;
    case 85: bytes.set_processor(Processor::kDec); break;
    case 86: bytes.set_processor(Processor::kMips); break;
    default:
      throw InputError::At(file, "parameter section byte 4 (processor type)", "84 (Intel), 85 (DEC) or 86 (MIPS)",
                           std::to_string(proc_byte));
  }
  header.num_points = bytes.U16(2, "header word 2");
  header.analog_words = bytes.U16(4, "header word 3");
  header.first_frame = bytes.U16(6, "header word 4");
  header.last_frame = bytes.U16(8, "header word 5");
  header.scale = bytes.Real(12, "header words 7-8 (scale)");
  header.data_start_block = bytes.U16(16, "header word 9");
  header.analog_per_frame = bytes.U16(18, "header word 10");
  header.rate_hz = bytes.Real(20, "header words 11-12 (frame rate)");
  header.param_blocks = bytes.U8(header.param_off + 2, "parameter section header");
  return header;
}

// Parses the parameter chain, which may run past the section's stated end but not into the data.
ParamTable ReadParameters(const ByteView& bytes, const C3dHeader& header, RepairLog& repairs) {
  const std::size_t data_off_header = header.data_start_block > 0 ? (header.data_start_block - 1) * kBlock : 0;
  std::size_t section_end = header.param_off + std::max<std::size_t>(header.param_blocks, 1) * kBlock;
  std::size_t hard_limit = bytes.size();
  if (data_off_header > header.param_off) hard_limit = std::min(hard_limit, data_off_header);
  ParamTable params(bytes);
  params.Parse(header.param_off, section_end, hard_limit, repairs);
  return params;
}

// Where and how the point frames are stored, after the parameters filled the header's gaps.
struct PointLayout {
  double scale = 0;  // integer storage: file units per step
  bool float_storage = false;
  double abs_scale = 0;      // residual units per step
  std::size_t data_off = 0;  // byte offset of the first frame
  double rate_hz = 0;
  std::size_t word_bytes = 0;
  std::size_t frame_bytes = 0;  // points and analog samples of one frame
};

PointLayout ResolvePointLayout(const ByteView& bytes, const C3dHeader& header, const ParamTable& params,
                               RepairLog& repairs) {
  const std::string& file = bytes.file();
  if (auto used = params.Count("POINT:USED"); used && *used != header.num_points)
    repairs.Add("c3d.point_used_differs_from_header");  // the header defines the data layout
  PointLayout layout;
  layout.scale = header.scale;
  if (!(std::isfinite(layout.scale) && layout.scale != 0.0)) {
    auto point_scale = params.Number("POINT:SCALE");
    if (!point_scale || !std::isfinite(*point_scale) || *point_scale == 0.0)
      throw InputError::At(file, "header words 7-8 (scale) and parameter POINT:SCALE", "a non-zero finite scale",
                           fmt::format("{}", layout.scale));
    layout.scale = *point_scale;
    repairs.Add("c3d.scale_from_parameter");
  }
  layout.float_storage = layout.scale < 0.0;
  layout.abs_scale = std::abs(layout.scale);
  std::size_t data_start_block = header.data_start_block;
  if (data_start_block == 0) {
    auto point_data_start = params.Count("POINT:DATA_START");
    if (!point_data_start || *point_data_start == 0)
      throw InputError::At(file, "header word 9 and parameter POINT:DATA_START", "a data start block >= 1", "0");
    data_start_block = static_cast<std::size_t>(*point_data_start);
    repairs.Add("c3d.data_start_from_parameter");
  }
  layout.data_off = (data_start_block - 1) * kBlock;
  if (layout.data_off >= bytes.size())
    throw InputError::At(file, "header word 9 (data start block)",
                         fmt::format("a block inside the file ({} blocks)", (bytes.size() + kBlock - 1) / kBlock),
                         fmt::format("block {}", data_start_block));
  layout.rate_hz = header.rate_hz;
  if (!(std::isfinite(layout.rate_hz) && layout.rate_hz > 0.0)) {
    auto point_rate = params.Number("POINT:RATE");
    if (!point_rate || !std::isfinite(*point_rate) || *point_rate <= 0.0)
      throw InputError::At(file, "header words 11-12 (frame rate) and parameter POINT:RATE", "a positive rate",
                           fmt::format("{}", layout.rate_hz));
    layout.rate_hz = *point_rate;
    repairs.Add("c3d.rate_from_parameter");
  }
  // Analog data is skipped, but its size must be right to find the next frame.
  layout.word_bytes = layout.float_storage ? 4 : 2;
  layout.frame_bytes = (static_cast<std::size_t>(header.num_points) * 4 + header.analog_words) * layout.word_bytes;
  return layout;
}

// The analog channels' count and rate (their samples are not read).
void ReadAnalogMetadata(const C3dHeader& header, const ParamTable& params, double rate_hz, MocapRecording* rec) {
  auto analog_used = params.Count("ANALOG:USED");
  if (header.analog_words > 0) {
    if (!analog_used) {
      rec->repairs.Add("c3d.analog_used_missing");
      analog_used = header.analog_per_frame > 0 ? header.analog_words / header.analog_per_frame : 0;
    } else if (header.analog_per_frame > 0 && *analog_used * header.analog_per_frame != header.analog_words) {
      rec->repairs.Add("c3d.analog_used_differs_from_header");
    }
    if (!params.Find("ANALOG:LABELS")) rec->repairs.Add("c3d.analog_labels_missing");
    auto analog_rate = params.Number("ANALOG:RATE");
    if (!analog_rate || !std::isfinite(*analog_rate) || *analog_rate <= 0.0) {
      rec->repairs.Add("c3d.analog_rate_missing");
      rec->metadata.analog_rate_hz = rate_hz * header.analog_per_frame;
    } else {
      rec->metadata.analog_rate_hz = *analog_rate;
    }
  }
  rec->metadata.analog_channels = static_cast<int>(header.analog_words > 0 ? analog_used.value_or(0) : 0);
}

struct FrameRange {
  std::int64_t first_frame = 0;
  std::int64_t num_frames = 0;
};

// The frame count: the header's 16-bit words overflow above 65535 frames, so the TRIAL fields,
// POINT:FRAMES or the file size may say more. Throws when the data holds fewer frames.
FrameRange CountFrames(const ByteView& bytes, const C3dHeader& header, const PointLayout& layout,
                       const ParamTable& params, RepairLog& repairs) {
  const std::string& file = bytes.file();
  const std::size_t data_off = layout.data_off, frame_bytes = layout.frame_bytes;
  const std::int64_t available =
      frame_bytes == 0 ? 0 : static_cast<std::int64_t>((bytes.size() - data_off) / frame_bytes);
  std::int64_t first_frame = header.first_frame;
  const std::int64_t header_frames =
      header.last_frame >= header.first_frame ? header.last_frame - header.first_frame + 1 : 0;
  std::int64_t num_frames = header_frames;
  std::string frames_source = "header words 4-5";
  auto start_field = params.Numbers("TRIAL:ACTUAL_START_FIELD");
  auto end_field = params.Numbers("TRIAL:ACTUAL_END_FIELD");
  auto as_u16 = [](double v) { return static_cast<std::int64_t>(v < 0 ? v + 65536 : v); };
  if (start_field.size() >= 2 && end_field.size() >= 2 && params.Find("TRIAL:ACTUAL_START_FIELD")->type == 2 &&
      params.Find("TRIAL:ACTUAL_END_FIELD")->type == 2) {
    const std::int64_t start = as_u16(start_field[0]) + 65536 * as_u16(start_field[1]);
    const std::int64_t end = as_u16(end_field[0]) + 65536 * as_u16(end_field[1]);
    if (end >= start && start >= 0) {
      // A zero first frame has header word 4 = 1 (header frames are 1-based).
      const bool header_agrees = end - start + 1 == header_frames &&
                                 (start == header.first_frame || (start == 0 && header.first_frame == 1));
      if (!header_agrees) repairs.Add("c3d.frames_from_trial_fields");
      first_frame = start;
      num_frames = end - start + 1;
      frames_source = "parameters TRIAL:ACTUAL_START_FIELD/ACTUAL_END_FIELD";
    }
  } else if (auto point_frames = params.Count("POINT:FRAMES"); point_frames && *point_frames != header_frames && *point_frames > 0) {
    repairs.Add("c3d.frames_from_point_frames");
    num_frames = *point_frames;
    frames_source = "parameter POINT:FRAMES";
  }
  if (header.last_frame == 65535 && frames_source == "header words 4-5" && available > num_frames) {
    num_frames = available;
    // Block padding after the last frame reads as whole frames of zero bytes.
    auto zero_frame = [&](std::int64_t f) {
      const auto chars = bytes.Chars(data_off + static_cast<std::size_t>(f) * frame_bytes, frame_bytes, "point data");
      return std::all_of(chars.begin(), chars.end(), [](char ch) { return ch == 0; });
    };
    while (num_frames > header_frames && zero_frame(num_frames - 1)) --num_frames;
    repairs.Add("c3d.frames_from_file_size");
    frames_source = "file size";
  }
  const int num_points = header.num_points;
  if (num_frames <= 0 || num_points == 0)
    throw InputError::At(file, num_points == 0 ? std::string("header word 2 (point count)") : frames_source,
                         "at least one frame of at least one point",
                         fmt::format("{} frames of {} points", num_frames, num_points));
  if (num_frames > available)
    throw InputError::At(file, "point data",
                         fmt::format("{} frames ({}) of {} bytes from byte {}", num_frames, frames_source, frame_bytes,
                                     data_off),
                         fmt::format("{} bytes in the file: truncated after frame {}", bytes.size(), available));
  return {first_frame, num_frames};
}

std::string FirstString(const ParamTable& params, const std::string& key) {
  auto v = params.Strings(key);
  return v.empty() ? std::string() : v[0];
}

struct PointLabels {
  std::vector<std::string> names;  // one per point, unique, without the subject prefix
  std::string subject_prefix;      // "Name:" or ""
};

// POINT:LABELS (continued in LABELS2, ...), the shared subject prefix stripped; empty labels
// are named by index and duplicates renamed.
PointLabels ReadPointLabels(const ParamTable& params, int num_points, RepairLog& repairs) {
  std::vector<std::string> labels = params.Strings("POINT:LABELS");
  for (int k = 2; labels.size() < static_cast<std::size_t>(num_points); ++k) {
    const std::string key = fmt::format("POINT:LABELS{}", k);
    if (!params.Find(key)) break;
    auto more = params.Strings(key);
    labels.insert(labels.end(), more.begin(), more.end());
  }
  if (labels.size() < static_cast<std::size_t>(num_points)) {
    repairs.Add("c3d.labels_missing", num_points - static_cast<std::int64_t>(labels.size()));
    for (std::size_t i = labels.size(); i < static_cast<std::size_t>(num_points); ++i) labels.push_back("");
  }
  labels.resize(static_cast<std::size_t>(num_points));
  const std::string prefix = detail::CommonSubjectPrefix(labels);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    labels[i] = StripPrefix(labels[i], prefix);
    if (labels[i].empty()) {
      labels[i] = fmt::format("POINT{}", i + 1);
      repairs.Add("c3d.label_empty_named_by_index");
    }
  }
  if (const std::int64_t renamed = MakeNamesUnique(labels).renamed; renamed > 0)
    repairs.Add("c3d.label_duplicate_renamed", renamed);
  return {std::move(labels), prefix};
}

// Subject and the writing software.
void ReadDescriptiveMetadata(const ParamTable& params, const std::string& subject_prefix, MocapMetadata* metadata) {
  if (!subject_prefix.empty()) {
    metadata->subject = subject_prefix.substr(0, subject_prefix.size() - 1);
  } else if (params.Count("SUBJECTS:USED").value_or(0) == 1) {
    auto names = params.Strings("SUBJECTS:NAMES");
    if (!names.empty()) metadata->subject = names[0];
  }
  metadata->manufacturer = FirstString(params, "MANUFACTURER:COMPANY");
  metadata->software = FirstString(params, "MANUFACTURER:SOFTWARE");
  metadata->software_version = FirstString(params, "MANUFACTURER:VERSION_LABEL");
  if (metadata->software_version.empty()) metadata->software_version = FirstString(params, "MANUFACTURER:SOFTWARE_VERSION");
}

// Millimetres per unit of POINT:UNITS (mm when missing); throws on a unit that is not a length.
double PointUnitToMm(const std::string& file, const ParamTable& params, MocapRecording* rec) {
  std::string units = FirstString(params, "POINT:UNITS");
  if (units.empty()) {
    units = "mm";
    rec->repairs.Add("c3d.point_units_missing_assumed_mm");
  }
  bool known = false;
  const double to_mm = LengthUnitToMm(units, &known);
  if (!known) throw InputError::At(file, "parameter POINT:UNITS", "mm, cm, m or in", input::Quote(units));
  rec->metadata.source_point_units = units;
  return to_mm;
}

// Which points are model outputs (angles, forces, ..., POINT:TYPE_GROUPS), and in which unit:
// label -> unit.
std::map<std::string, std::string> ModelOutputUnits(const ParamTable& params, const std::string& subject_prefix) {
  std::vector<std::pair<std::string, std::string>> type_groups = {
      {"ANGLES", "ANGLE"},     {"FORCES", "FORCE"},         {"MOMENTS", "MOMENT"},
      {"POWERS", "POWER"},     {"SCALARS", "SCALAR"},       {"REACTIONS", "REACTION"},
      {"MODELED_MARKERS", "MODELED_MARKER"}};
  if (auto extra_groups = params.Strings("POINT:TYPE_GROUPS"); extra_groups.size() >= 2) {
    for (std::size_t i = 0; i + 1 < extra_groups.size(); i += 2)
      if (!extra_groups[i].empty()) type_groups.emplace_back(Upper(extra_groups[i]), Upper(extra_groups[i + 1]));
  }
  std::map<std::string, std::string> output_unit;
  for (const auto& [group, unit_prefix] : type_groups) {
    const std::string unit = FirstString(params, "POINT:" + unit_prefix + "_UNITS");
    for (const auto& l : params.Strings("POINT:" + group)) {
      const std::string name = StripPrefix(l, subject_prefix);
      if (!name.empty() && !output_unit.count(name)) output_unit[name] = unit;
    }
  }
  return output_unit;
}

struct Sample {
  double x, y, z;
  bool valid;
  double residual;  // in file units
};

// One point of one frame. Counts float residuals that are plain values, not packed words.
Sample ReadSample(const ByteView& bytes, const PointLayout& layout, std::size_t off, const std::string& record,
                  std::int64_t* num_plain_residual) {
  Sample s{};
  if (layout.float_storage) {
    s.x = bytes.Real(off, record);
    s.y = bytes.Real(off + 4, record);
    s.z = bytes.Real(off + 8, record);
    const double r = bytes.Real(off + 12, record);
    // The float normally holds the 16-bit residual word; writers that store it
    // unsigned give 65535 for -1 (e.g. Vicon Workstation DEC files).
    if (!std::isfinite(r) || r < 0.0 || r > 65535.0) {
      s.valid = false;
    } else if (r != std::floor(r)) {
      s.valid = true;  // a plain residual value, not a packed word
      s.residual = r;
      ++*num_plain_residual;
    } else {
      const int w = static_cast<int>(r);
      s.valid = w < 32768;
      s.residual = s.valid ? static_cast<double>(w & 0xff) * layout.abs_scale : kNaN;
    }
  } else {
    s.x = bytes.I16(off, record) * layout.scale;
    s.y = bytes.I16(off + 2, record) * layout.scale;
    s.z = bytes.I16(off + 4, record) * layout.scale;
    const std::int16_t r = bytes.I16(off + 6, record);
    s.valid = r >= 0;
    s.residual = s.valid ? static_cast<double>(r & 0xff) * layout.abs_scale : kNaN;
  }
  return s;
}

// Reads every frame's markers (in mm; invalid, non-finite and all-zero samples stay missing)
// and model outputs (in file units) into `out`, counting the missing samples as repairs.
void ReadPointFrames(const ByteView& bytes, const PointLayout& layout, const std::vector<int>& marker_points,
                     const std::vector<int>& output_points, double to_mm, int num_frames, MocapRecording* out) {
  std::int64_t num_plain_residual = 0;
  std::int64_t num_invalid = 0, num_nonfinite = 0, num_zero = 0;
  const std::string record = "point data";
  for (int f = 0; f < num_frames; ++f) {
    const std::size_t frame_off = layout.data_off + static_cast<std::size_t>(f) * layout.frame_bytes;
    auto point_off = [&](int point) { return frame_off + static_cast<std::size_t>(point) * 4 * layout.word_bytes; };
    for (std::size_t mi = 0; mi < marker_points.size(); ++mi) {
      const Sample s = ReadSample(bytes, layout, point_off(marker_points[mi]), record, &num_plain_residual);
      const int m = static_cast<int>(mi);
      if (!s.valid) {
        ++num_invalid;
        continue;
      }
      if (!std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.z)) {
        ++num_nonfinite;
        continue;
      }
      if (s.x == 0.0 && s.y == 0.0 && s.z == 0.0) {
        ++num_zero;
        continue;
      }
      out->positions_mm[static_cast<std::size_t>(f)].col(m) = Eigen::Vector3d(s.x, s.y, s.z) * to_mm;
      out->visible(f, m) = true;
      out->residual_mm(f, m) = s.residual * to_mm;
    }
    for (std::size_t oi = 0; oi < output_points.size(); ++oi) {
      const Sample s = ReadSample(bytes, layout, point_off(output_points[oi]), record, &num_plain_residual);
      if (!s.valid || !std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.z)) continue;
      out->model_outputs[oi].values.row(f) = Eigen::RowVector3d(s.x, s.y, s.z);
    }
  }
  out->repairs.Add("c3d.residual_negative_missing", num_invalid);
  out->repairs.Add("c3d.nonfinite_coordinate_missing", num_nonfinite);
  out->repairs.Add("c3d.zero_position_missing", num_zero);
  out->repairs.Add("c3d.float_residual_not_a_word", num_plain_residual);
}

}  // namespace

MocapRecording ReadC3d(const std::filesystem::path& path) {
  const std::string file = path.string();
  const std::string data = ReadFile(path);
  // Header-side facts (metadata, repairs, frame range) gathered before the frames are read.
  MocapRecording rec;
  rec.metadata.source_format = "c3d";
  ByteView bytes(data, SkipLeadingZeroBlocks(data, file, rec.repairs), file);
  const C3dHeader header = ReadHeader(bytes);
  const ParamTable params = ReadParameters(bytes, header, rec.repairs);
  const PointLayout layout = ResolvePointLayout(bytes, header, params, rec.repairs);
  rec.rate_hz = layout.rate_hz;
  ReadAnalogMetadata(header, params, layout.rate_hz, &rec);
  const FrameRange frames = CountFrames(bytes, header, layout, params, rec.repairs);
  rec.first_frame = frames.first_frame;

  const int num_points = header.num_points;
  const PointLabels labels = ReadPointLabels(params, num_points, rec.repairs);
  ReadDescriptiveMetadata(params, labels.subject_prefix, &rec.metadata);
  const double to_mm = PointUnitToMm(file, params, &rec);
  std::map<std::string, std::string> output_unit = ModelOutputUnits(params, labels.subject_prefix);
  // Per-point units written by WriteC3d, exact where a POINT group mixes units.
  const auto per_point_units = params.Strings("POINT:HANDPOSE_UNITS");
  std::vector<int> marker_points;
  std::vector<int> output_points;
  for (int p = 0; p < num_points; ++p)
    (output_unit.count(labels.names[static_cast<std::size_t>(p)]) ? output_points : marker_points).push_back(p);

  const int num_frames = static_cast<int>(frames.num_frames);
  std::vector<std::string> marker_labels;
  for (int p : marker_points) marker_labels.push_back(labels.names[static_cast<std::size_t>(p)]);
  MocapRecording out = MakeEmptyRecording(num_frames, std::move(marker_labels), layout.rate_hz);
  out.first_frame = rec.first_frame;
  out.metadata = rec.metadata;
  out.repairs = rec.repairs;
  for (int p : output_points) {
    MocapChannel ch;
    ch.name = labels.names[static_cast<std::size_t>(p)];
    ch.components = {"X", "Y", "Z"};
    std::string unit = output_unit[ch.name];
    if (static_cast<std::size_t>(p) < per_point_units.size() && !per_point_units[static_cast<std::size_t>(p)].empty())
      unit = per_point_units[static_cast<std::size_t>(p)];
    ch.units.assign(3, unit);
    ch.values.setConstant(num_frames, 3, kNaN);
    out.model_outputs.push_back(std::move(ch));
  }
  ReadPointFrames(bytes, layout, marker_points, output_points, to_mm, num_frames, &out);
  // Length-valued outputs (modelled markers) follow the point unit conversion.
  for (auto& ch : out.model_outputs) {
    bool is_length = false;
    const double f = LengthUnitToMm(ch.units[0], &is_length);
    if (is_length) {
      ch.values *= f;
      ch.units.assign(3, "mm");
    }
  }
  return out;
}

// ------------------------------------------------------------------ writer --

namespace {

class ParamWriter {
 public:
  explicit ParamWriter(std::string file) : file_(std::move(file)) {}
  void Group(int id, const std::string& name) {
    Header(name, static_cast<std::int8_t>(-id));
    std::string body(1, '\0');  // empty description
    Finish(body);
  }
  void Int16s(int gid, const std::string& name, const std::vector<std::int16_t>& v, bool scalar = false) {
    std::string body;
    body += static_cast<char>(2);
    AppendDims(body, scalar ? std::vector<std::size_t>{} : std::vector<std::size_t>{v.size()});
    for (auto x : v) AppendU16(body, static_cast<std::uint16_t>(x));
    Param(gid, name, body);
  }
  void Floats(int gid, const std::string& name, const std::vector<float>& v, bool scalar = false) {
    std::string body;
    body += static_cast<char>(4);
    AppendDims(body, scalar ? std::vector<std::size_t>{} : std::vector<std::size_t>{v.size()});
    for (float x : v) {
      const auto bits = std::bit_cast<std::uint32_t>(x);
      for (int i = 0; i < 4; ++i) body += static_cast<char>((bits >> (8 * i)) & 0xffu);
    }
    Param(gid, name, body);
  }
  void Strings(int gid, const std::string& name, const std::vector<std::string>& v) {
    std::size_t len = 1;
    for (const auto& s : v) len = std::max(len, s.size());
    if (len > 255 || v.size() > 255)
      throw InputError::At(file_, "parameter " + name, "at most 255 strings of at most 255 characters",
                           fmt::format("{} strings, longest {}", v.size(), len));
    std::string body;
    body += static_cast<char>(-1);
    AppendDims(body, {len, v.size()});
    for (const auto& s : v) body += s + std::string(len - s.size(), ' ');
    Param(gid, name, body);
  }
  void String(int gid, const std::string& name, const std::string& s) {
    std::string body;
    body += static_cast<char>(-1);
    AppendDims(body, {std::max<std::size_t>(s.size(), 1)});
    body += s.empty() ? std::string(" ") : s;
    Param(gid, name, body);
  }
  // Terminates the chain: the last record's offset is 0 per the spec.
  std::string Finalize() {
    if (last_offset_pos_ != std::string::npos) {
      out_[last_offset_pos_] = 0;
      out_[last_offset_pos_ + 1] = 0;
    }
    return out_;
  }

 private:
  static void AppendU16(std::string& s, std::uint16_t v) {
    s += static_cast<char>(v & 0xffu);
    s += static_cast<char>(v >> 8);
  }
  void AppendDims(std::string& body, const std::vector<std::size_t>& dims) {
    body += static_cast<char>(dims.size());
    for (auto d : dims) {
      if (d > 255) throw InputError::At(file_, "parameter dimension", "at most 255", std::to_string(d));
      body += static_cast<char>(d);
    }
  }
  void Header(const std::string& name, std::int8_t id) {
    out_ += static_cast<char>(name.size());
    out_ += static_cast<char>(id);
    out_ += name;
  }
  void Param(int gid, const std::string& name, std::string body) {
    Header(name, static_cast<std::int8_t>(gid));
    body += '\0';  // empty description
    Finish(body);
  }
  void Finish(const std::string& body) {
    const std::size_t offset = 2 + body.size();
    if (offset > 32767)
      throw InputError::At(file_, "parameter record", "a record shorter than 32767 bytes",
                           std::to_string(offset));
    last_offset_pos_ = out_.size();
    AppendU16(out_, static_cast<std::uint16_t>(offset));
    out_ += body;
  }

  std::string file_;
  std::string out_;
  std::size_t last_offset_pos_ = std::string::npos;
};

void PutU16(std::string& s, std::size_t off, std::uint16_t v) {
  s[off] = static_cast<char>(v & 0xffu);
  s[off + 1] = static_cast<char>(v >> 8);
}
void PutF32(std::string& s, std::size_t off, float v) {
  const auto bits = std::bit_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i) s[off + static_cast<std::size_t>(i)] = static_cast<char>((bits >> (8 * i)) & 0xffu);
}

std::string OutputGroup(const std::string& unit) {
  const std::string u = Upper(unit);
  if (u == "DEG" || u == "RAD") return "ANGLES";
  if (u == "N" || u == "N/KG") return "FORCES";
  if (u == "NMM" || u == "N.MM" || u == "N.MM/KG" || u == "NM" || u == "N.M" || u == "NMM/KG") return "MOMENTS";
  if (u == "W" || u == "W/KG") return "POWERS";
  if (u == "MM") return "MODELED_MARKERS";
  return "SCALARS";
}

}  // namespace

void WriteC3d(const std::filesystem::path& path, const MocapRecording& recording, const C3dWriteOptions& options) {
  const std::string file = path.string();
  recording.CheckInvariants(file);
  const int nf = recording.num_frames();
  const int nm = recording.num_markers();
  if (nf == 0) throw InputError::At(file, "recording", "at least one frame", "0 frames");
  for (const auto& ch : recording.model_outputs)
    if (ch.components.size() != 3)
      throw InputError::At(file, "model output " + ch.name, "3 components to store it as a C3D point",
                           std::to_string(ch.components.size()));
  const int np = nm + static_cast<int>(recording.model_outputs.size());
  if (np == 0 || np > 65535) throw InputError::At(file, "recording", "1 to 65535 points", std::to_string(np));
  if (recording.first_frame < 0) throw InputError::At(file, "first_frame", ">= 0", std::to_string(recording.first_frame));

  double scale = options.scale;
  if (options.integer_storage) {
    double max_abs = 0.0;
    for (const auto& p : recording.positions_mm)
      for (Eigen::Index i = 0; i < p.size(); ++i)
        if (std::isfinite(p.data()[i])) max_abs = std::max(max_abs, std::abs(p.data()[i]));
    for (const auto& ch : recording.model_outputs)
      for (Eigen::Index i = 0; i < ch.values.size(); ++i)
        if (std::isfinite(ch.values.data()[i])) max_abs = std::max(max_abs, std::abs(ch.values.data()[i]));
    if (scale <= 0.0) scale = max_abs > 0.0 ? max_abs / 32000.0 : 1.0;
    if (max_abs / scale > 32767.0)
      throw InputError::At(file, "C3dWriteOptions::scale", fmt::format("a scale >= {} for int16 storage", max_abs / 32767.0),
                           fmt::format("{}", scale));
  } else if (scale <= 0.0) {
    scale = 0.1;
  }
  scale = static_cast<double>(static_cast<float>(scale));  // what readers will see in the header
  const double header_scale = options.integer_storage ? scale : -scale;
  const float rate = static_cast<float>(recording.rate_hz);

  // Parameters. The data-start block depends on the parameter size, so the
  // section is built twice: once to measure, once with the final value.
  std::vector<std::string> labels = recording.marker_labels;
  std::vector<std::string> units(static_cast<std::size_t>(nm), "mm");
  std::map<std::string, std::vector<std::string>> groups;  // ANGLES -> labels
  std::map<std::string, std::string> group_unit;
  for (const auto& ch : recording.model_outputs) {
    labels.push_back(ch.name);
    units.push_back(ch.units[0]);
    const std::string g = OutputGroup(ch.units[0]);
    groups[g].push_back(ch.name);
    group_unit.emplace(g, ch.units[0]);
  }
  const std::int64_t last = recording.first_frame + nf - 1;
  auto build_params = [&](std::uint16_t data_start) {
    ParamWriter w(file);
    w.Group(1, "POINT");
    w.Int16s(1, "USED", {static_cast<std::int16_t>(static_cast<std::uint16_t>(np))}, true);
    w.Floats(1, "SCALE", {static_cast<float>(header_scale)}, true);
    w.Floats(1, "RATE", {rate}, true);
    w.Int16s(1, "DATA_START", {static_cast<std::int16_t>(data_start)}, true);
    if (nf <= 32767) w.Int16s(1, "FRAMES", {static_cast<std::int16_t>(nf)}, true);
    else w.Floats(1, "FRAMES", {static_cast<float>(nf)}, true);  // as Vicon does above 32767
    for (std::size_t k = 0; k * 255 < labels.size(); ++k) {
      const auto b = labels.begin() + static_cast<std::ptrdiff_t>(k * 255);
      const auto e = labels.begin() + static_cast<std::ptrdiff_t>(std::min(labels.size(), (k + 1) * 255));
      w.Strings(1, k == 0 ? "LABELS" : fmt::format("LABELS{}", k + 1), std::vector<std::string>(b, e));
      w.Strings(1, k == 0 ? "DESCRIPTIONS" : fmt::format("DESCRIPTIONS{}", k + 1),
                std::vector<std::string>(static_cast<std::size_t>(e - b), ""));
    }
    w.String(1, "UNITS", "mm");
    for (const auto& [g, names] : groups) {
      if (names.size() > 255)
        throw InputError::At(file, "POINT:" + g, "at most 255 model outputs per group", std::to_string(names.size()));
      w.Strings(1, g, names);
      const std::string unit_param = g == "MODELED_MARKERS" ? "MODELED_MARKER_UNITS" : g.substr(0, g.size() - 1) + "_UNITS";
      w.String(1, unit_param, group_unit[g]);
    }
    if (units.size() <= 255) w.Strings(1, "HANDPOSE_UNITS", units);
    w.Group(2, "ANALOG");
    w.Int16s(2, "USED", {0}, true);
    w.Floats(2, "RATE", {rate}, true);
    w.Floats(2, "GEN_SCALE", {1.0f}, true);
    w.Group(3, "TRIAL");
    auto split = [](std::int64_t v) {
      return std::vector<std::int16_t>{static_cast<std::int16_t>(static_cast<std::uint16_t>(v & 0xffff)),
                                       static_cast<std::int16_t>(static_cast<std::uint16_t>((v >> 16) & 0xffff))};
    };
    w.Int16s(3, "ACTUAL_START_FIELD", split(recording.first_frame));
    w.Int16s(3, "ACTUAL_END_FIELD", split(last));
    w.Floats(3, "CAMERA_RATE", {rate}, true);
    w.Group(4, "MANUFACTURER");
    w.String(4, "COMPANY", "handpose");
    w.String(4, "SOFTWARE", "handpose");
    w.String(4, "VERSION_LABEL", options.software_version);
    if (!recording.metadata.subject.empty()) {
      w.Group(5, "SUBJECTS");
      w.Int16s(5, "USED", {1}, true);
      w.Strings(5, "NAMES", {recording.metadata.subject});
      w.Int16s(5, "USES_PREFIXES", {0}, true);
    }
    return w.Finalize();
  };
  std::string params = build_params(0);
  const std::size_t param_blocks = (4 + params.size() + kBlock - 1) / kBlock;
  if (param_blocks > 255) throw InputError::At(file, "parameter section", "at most 255 blocks", std::to_string(param_blocks));
  const std::size_t data_start = 2 + param_blocks;
  if (data_start > 65535) throw InputError::At(file, "data start", "a block below 65536", std::to_string(data_start));
  params = build_params(static_cast<std::uint16_t>(data_start));

  const std::size_t word = options.integer_storage ? 2 : 4;
  const std::size_t frame_bytes = static_cast<std::size_t>(np) * 4 * word;
  std::string out((data_start - 1) * kBlock, '\0');
  out.reserve(out.size() + frame_bytes * static_cast<std::size_t>(nf) + kBlock);
  out[0] = 2;
  out[1] = 0x50;
  PutU16(out, 2, static_cast<std::uint16_t>(np));
  PutU16(out, 4, 0);
  // Header frames are 1-based: a zero first frame is written as 1 and the last
  // frame shifted with it, so that words 4-5 count the frames POINT:FRAMES holds
  // (TRIAL:ACTUAL_*_FIELD keep the true numbers; the reader accepts this pair).
  const std::int64_t header_first = std::clamp<std::int64_t>(recording.first_frame, 1, 65535);
  const std::int64_t header_last = std::clamp<std::int64_t>(header_first + nf - 1, 1, 65535);
  PutU16(out, 6, static_cast<std::uint16_t>(header_first));
  PutU16(out, 8, static_cast<std::uint16_t>(header_last));
  PutU16(out, 10, 0);
  PutF32(out, 12, static_cast<float>(header_scale));
  PutU16(out, 16, static_cast<std::uint16_t>(data_start));
  PutU16(out, 18, 0);
  PutF32(out, 20, rate);
  PutU16(out, 2 * 149, 12345);  // word 150: label/range section key, as most writers emit
  const std::size_t poff = kBlock;
  out[poff + 0] = 1;
  out[poff + 1] = 0x50;
  out[poff + 2] = static_cast<char>(param_blocks);
  out[poff + 3] = 84;  // Intel
  std::memcpy(out.data() + poff + 4, params.data(), params.size());

  std::string frame(frame_bytes, '\0');
  auto put_point = [&](std::size_t p, bool valid, double x, double y, double z, double residual_mm) {
    const std::size_t off = p * 4 * word;
    std::int16_t rword = -1;
    if (valid) {
      const double r = std::isfinite(residual_mm) ? std::round(residual_mm / scale) : 0.0;
      rword = static_cast<std::int16_t>(std::clamp(r, 0.0, 255.0));
    }
    if (!valid) x = y = z = 0.0;
    if (options.integer_storage) {
      PutU16(frame, off, static_cast<std::uint16_t>(static_cast<std::int16_t>(std::lround(x / scale))));
      PutU16(frame, off + 2, static_cast<std::uint16_t>(static_cast<std::int16_t>(std::lround(y / scale))));
      PutU16(frame, off + 4, static_cast<std::uint16_t>(static_cast<std::int16_t>(std::lround(z / scale))));
      PutU16(frame, off + 6, static_cast<std::uint16_t>(rword));
    } else {
      PutF32(frame, off, static_cast<float>(x));
      PutF32(frame, off + 4, static_cast<float>(y));
      PutF32(frame, off + 8, static_cast<float>(z));
      PutF32(frame, off + 12, static_cast<float>(rword));
    }
  };
  for (int f = 0; f < nf; ++f) {
    const auto& pos = recording.positions_mm[static_cast<std::size_t>(f)];
    for (int m = 0; m < nm; ++m)
      put_point(static_cast<std::size_t>(m), recording.visible(f, m), pos(0, m), pos(1, m), pos(2, m),
                recording.residual_mm(f, m));
    for (std::size_t c = 0; c < recording.model_outputs.size(); ++c) {
      const auto row = recording.model_outputs[c].values.row(f);
      put_point(static_cast<std::size_t>(nm) + c, row.allFinite(), row(0), row(1), row(2), kNaN);
    }
    out += frame;
  }
  out.resize((out.size() + kBlock - 1) / kBlock * kBlock, '\0');
  WriteFileAtomic(path, out);
}

}  // namespace handpose::io
