// libFuzzer target: the HDF5 dataset readers (estimation::ReadSession,
// estimation::ReadEstimationModel, io::ReadGraspSamples), structure-aware.
//
// Flipping bytes of an HDF5 file mostly exercises libhdf5's own parser (its
// checksums and B-trees reject the file before our code runs). What our readers
// must survive is a well-formed HDF5 file with the wrong contents: a missing
// dataset, another shape, dtype or rank, NaN or huge values, a wrong attribute.
// So the input is a mutation program, not a file: its first byte picks one of
// three template files (written once by the library's own writers, so the
// templates follow the formats as they change), the following bytes are
// mutations applied to that template's object tree, and the mutated tree is
// written with the HDF5 C API and handed to the reader (contract: fuzz_target.hpp).
#include <hdf5.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "fuzz_target.hpp"
#include "handpose/estimation/model_file.hpp"
#include "handpose/estimation/session_file.hpp"
#include "handpose/io/grasp_samples.hpp"

namespace {

namespace fs = std::filesystem;

// Element kinds a mutated dataset or attribute may take.
enum class Kind : std::uint8_t { kF64, kF32, kI8, kU8, kI16, kI32, kI64, kU64, kString, kCount };

hid_t NativeType(Kind kind) {
  switch (kind) {
    case Kind::kF64: return H5T_NATIVE_DOUBLE;
    case Kind::kF32: return H5T_NATIVE_FLOAT;
    case Kind::kI8: return H5T_NATIVE_INT8;
    case Kind::kU8: return H5T_NATIVE_UINT8;
    case Kind::kI16: return H5T_NATIVE_INT16;
    case Kind::kI32: return H5T_NATIVE_INT32;
    case Kind::kI64: return H5T_NATIVE_INT64;
    case Kind::kU64: return H5T_NATIVE_UINT64;
    default: return H5T_NATIVE_DOUBLE;
  }
}

Kind KindOf(hid_t type) {
  const H5T_class_t cls = H5Tget_class(type);
  if (cls == H5T_STRING) return Kind::kString;
  const std::size_t size = H5Tget_size(type);
  if (cls == H5T_FLOAT) return size == 4 ? Kind::kF32 : Kind::kF64;
  const bool is_signed = H5Tget_sign(type) == H5T_SGN_2;
  switch (size) {
    case 1: return is_signed ? Kind::kI8 : Kind::kU8;
    case 2: return Kind::kI16;
    case 4: return Kind::kI32;
    default: return is_signed ? Kind::kI64 : Kind::kU64;
  }
}

// A dataset or attribute held in memory: numbers as doubles (the conversion on write
// to the element kind is where huge values and NaN meet integer types), strings as strings.
struct Value {
  Kind kind = Kind::kF64;
  std::vector<hsize_t> dims;  // {} = scalar
  std::vector<double> numbers;
  std::vector<std::string> strings;
};

struct Attribute {
  std::string name;
  Value value;
};

struct Node {
  std::string path;  // "/" for the root
  bool is_group = false;
  Value value;       // datasets only
  std::vector<Attribute> attributes;
};

using Tree = std::vector<Node>;

std::size_t Elements(const std::vector<hsize_t>& dims) {
  std::size_t n = 1;
  for (hsize_t d : dims) n *= static_cast<std::size_t>(d);
  return n;
}

// ---- reading a template file into a Tree (the writers' output: small, well-formed)

Value ReadValue(hid_t object, bool is_attribute) {
  Value value;
  const hid_t type = is_attribute ? H5Aget_type(object) : H5Dget_type(object);
  const hid_t space = is_attribute ? H5Aget_space(object) : H5Dget_space(object);
  value.kind = KindOf(type);
  const int rank = H5Sget_simple_extent_ndims(space);
  value.dims.resize(static_cast<std::size_t>(std::max(rank, 0)));
  if (rank > 0) H5Sget_simple_extent_dims(space, value.dims.data(), nullptr);
  const std::size_t n = Elements(value.dims);
  if (value.kind == Kind::kString) {
    if (H5Tis_variable_str(type) > 0) {
      std::vector<char*> raw(n, nullptr);
      const hid_t memtype = H5Tcopy(H5T_C_S1);
      H5Tset_size(memtype, H5T_VARIABLE);
      H5Tset_cset(memtype, H5T_CSET_UTF8);
      if (is_attribute) H5Aread(object, memtype, raw.data());
      else H5Dread(object, memtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data());
      for (char* s : raw) value.strings.emplace_back(s ? s : "");
      H5Dvlen_reclaim(memtype, space, H5P_DEFAULT, raw.data());
      H5Tclose(memtype);
    } else {
      const std::size_t width = H5Tget_size(type);
      std::vector<char> raw(n * width + 1, '\0');
      if (is_attribute) H5Aread(object, type, raw.data());
      else H5Dread(object, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data());
      for (std::size_t i = 0; i < n; ++i) {
        const char* s = raw.data() + i * width;
        value.strings.emplace_back(s, strnlen(s, width));
      }
    }
  } else {
    value.numbers.resize(n);
    if (is_attribute) H5Aread(object, H5T_NATIVE_DOUBLE, value.numbers.data());
    else H5Dread(object, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, value.numbers.data());
  }
  H5Sclose(space);
  H5Tclose(type);
  return value;
}

herr_t CollectAttribute(hid_t object, const char* name, const H5A_info_t*, void* data) {
  const hid_t attribute = H5Aopen(object, name, H5P_DEFAULT);
  static_cast<std::vector<Attribute>*>(data)->push_back({name, ReadValue(attribute, true)});
  H5Aclose(attribute);
  return 0;
}

herr_t CollectObject(hid_t file, const char* name, const H5O_info_t* info, void* data) {
  Node node;
  node.path = std::string(name) == "." ? "/" : "/" + std::string(name);
  const hid_t object = H5Oopen(file, name, H5P_DEFAULT);
  node.is_group = info->type == H5O_TYPE_GROUP;
  if (info->type == H5O_TYPE_DATASET) node.value = ReadValue(object, false);
  H5Aiterate2(object, H5_INDEX_NAME, H5_ITER_INC, nullptr, CollectAttribute, &node.attributes);
  H5Oclose(object);
  static_cast<Tree*>(data)->push_back(std::move(node));
  return 0;
}

Tree ReadTree(const fs::path& path) {
  Tree tree;
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) {
    std::fprintf(stderr, "fuzz h5_files: cannot open the template %s\n", path.c_str());
    std::abort();
  }
  H5Ovisit(file, H5_INDEX_NAME, H5_ITER_INC, CollectObject, &tree);
  H5Fclose(file);
  return tree;
}

// ---- writing a (mutated) Tree

// A double converted to an integer kind without UB: saturated, NaN -> 0. The reader sees
// the saturated value, which is as hostile as the original.
template <typename T>
T Saturate(double v) {
  if (std::isnan(v)) return 0;
  if (v <= static_cast<double>(std::numeric_limits<T>::lowest())) return std::numeric_limits<T>::lowest();
  if (v >= static_cast<double>(std::numeric_limits<T>::max())) return std::numeric_limits<T>::max();
  return static_cast<T>(v);
}

template <typename T>
std::vector<T> Converted(const std::vector<double>& numbers) {
  std::vector<T> out(numbers.size());
  for (std::size_t i = 0; i < numbers.size(); ++i) {
    if constexpr (std::is_floating_point_v<T>) out[i] = static_cast<T>(numbers[i]);
    else out[i] = Saturate<T>(numbers[i]);
  }
  return out;
}

// Writes `value` through `write(memtype, buffer)`; the element count must match the dims.
template <typename Write>
void WriteBuffer(const Value& value, Write write) {
  switch (value.kind) {
    case Kind::kString: {
      std::vector<const char*> raw;
      for (const std::string& s : value.strings) raw.push_back(s.c_str());
      const hid_t memtype = H5Tcopy(H5T_C_S1);
      H5Tset_size(memtype, H5T_VARIABLE);
      H5Tset_cset(memtype, H5T_CSET_UTF8);
      write(memtype, raw.data());
      H5Tclose(memtype);
      return;
    }
    case Kind::kF64: write(H5T_NATIVE_DOUBLE, value.numbers.data()); return;
    case Kind::kF32: write(H5T_NATIVE_FLOAT, Converted<float>(value.numbers).data()); return;
    case Kind::kI8: write(H5T_NATIVE_INT8, Converted<std::int8_t>(value.numbers).data()); return;
    case Kind::kU8: write(H5T_NATIVE_UINT8, Converted<std::uint8_t>(value.numbers).data()); return;
    case Kind::kI16: write(H5T_NATIVE_INT16, Converted<std::int16_t>(value.numbers).data()); return;
    case Kind::kI32: write(H5T_NATIVE_INT32, Converted<std::int32_t>(value.numbers).data()); return;
    case Kind::kI64: write(H5T_NATIVE_INT64, Converted<std::int64_t>(value.numbers).data()); return;
    case Kind::kU64: write(H5T_NATIVE_UINT64, Converted<std::uint64_t>(value.numbers).data()); return;
    default: return;
  }
}

hid_t FileType(const Value& value) {
  if (value.kind != Kind::kString) return H5Tcopy(NativeType(value.kind));
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  return type;
}

// Element storage must match the dims after every mutation.
void Normalize(Value& value) {
  const std::size_t n = Elements(value.dims);
  if (value.kind == Kind::kString) {
    value.strings.resize(n);
  } else {
    value.numbers.resize(n, 0.0);
  }
}

void WriteAttributes(hid_t object, const std::vector<Attribute>& attributes) {
  for (const Attribute& a : attributes) {
    if (H5Aexists(object, a.name.c_str()) > 0) continue;  // a renamed duplicate
    const hid_t space = a.value.dims.empty() ? H5Screate(H5S_SCALAR)
                                             : H5Screate_simple(static_cast<int>(a.value.dims.size()), a.value.dims.data(), nullptr);
    const hid_t type = FileType(a.value);
    const hid_t attribute = H5Acreate2(object, a.name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
    if (attribute >= 0) {
      WriteBuffer(a.value, [&](hid_t memtype, const void* buffer) { H5Awrite(attribute, memtype, buffer); });
      H5Aclose(attribute);
    }
    H5Tclose(type);
    H5Sclose(space);
  }
}

// Returns false when HDF5 refused the tree (a name clash after a rename, say): such an
// input says nothing about the readers and is skipped.
bool WriteTree(const Tree& tree, const fs::path& path) {
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file < 0) return false;
  const hid_t links = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(links, 1);
  bool ok = true;
  for (const Node& node : tree) {
    hid_t object = -1;
    if (node.path == "/") {
      object = H5Oopen(file, "/", H5P_DEFAULT);
    } else if (node.is_group && H5Lexists(file, node.path.c_str(), H5P_DEFAULT) > 0) {
      object = H5Oopen(file, node.path.c_str(), H5P_DEFAULT);
    } else if (node.is_group) {
      object = H5Gcreate2(file, node.path.c_str(), links, H5P_DEFAULT, H5P_DEFAULT);
    } else {
      const Value& v = node.value;
      const hid_t space = v.dims.empty() ? H5Screate(H5S_SCALAR)
                                         : H5Screate_simple(static_cast<int>(v.dims.size()), v.dims.data(), nullptr);
      const hid_t type = FileType(v);
      object = H5Dcreate2(file, node.path.c_str(), type, space, links, H5P_DEFAULT, H5P_DEFAULT);
      if (object >= 0 && Elements(v.dims) > 0)
        WriteBuffer(v, [&](hid_t memtype, const void* buffer) {
          H5Dwrite(object, memtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer);
        });
      H5Tclose(type);
      H5Sclose(space);
    }
    if (object < 0) {
      ok = false;
      break;
    }
    WriteAttributes(object, node.attributes);
    H5Oclose(object);
  }
  H5Pclose(links);
  H5Fclose(file);
  return ok;
}

// ---- the templates, written by the library's writers

handpose::estimation::TrainingSet TemplateSession() {
  using namespace handpose::estimation;
  const std::vector<std::string> names = {"root_tx", "root_ty", "root_tz", "root_rz", "root_rx", "root_ry", "index_mcp_x"};
  const std::vector<bool> angular = {false, false, false, true, true, true, true};
  const std::vector<bool> wraps = {false, false, false, true, true, false, false};
  TrainingSet set;
  set.layout = PoseLayout::FromNames(names, angular, wraps, "template");
  const int n = 24;
  set.poses.resize(n, static_cast<Eigen::Index>(names.size()));
  for (int i = 0; i < n; ++i) {
    LabelledTouch touch;
    touch.down_mask = static_cast<std::uint8_t>(1 + (i * 7) % 31);
    std::array<std::int64_t, kFingers> ids{};
    for (int f = 0; f < kFingers; ++f) {
      touch.position_in(f, 0) = 2.0 + f + 0.05 * i;
      touch.position_in(f, 1) = 3.0 + 0.1 * f - 0.02 * i;
      ids[static_cast<std::size_t>(f)] = touch.down(f) ? 10 * i + f : -1;
    }
    set.touches.push_back(touch);
    set.contact_ids.push_back(ids);
    for (Eigen::Index d = 0; d < set.poses.cols(); ++d) set.poses(i, d) = 0.01 * (i + 1) * (d + 1);
    set.trial.push_back(i < n / 2 ? 0 : 1);
    set.time_s.push_back(0.01 * i);
  }
  return set;
}

handpose::io::GraspSamples TemplateGraspSamples() {
  handpose::io::GraspSamples s;
  s.class_names = {"idle", "power", "precision"};
  s.trial_names = {"t0", "t1"};
  s.subject_names = {"S1"};
  s.object_names = {"bottle"};
  s.image_height = s.image_width = 4;
  s.crop_height = s.crop_width = 2;
  const int n = 8;
  s.gaze_rel.resize(n, 2);
  s.vr_hand.resize(n, handpose::io::kVrHandDims);
  s.vr_gaze.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    s.label.push_back(i % 3);
    s.trial.push_back(i < n / 2 ? 0 : 1);
    s.subject.push_back(0);
    s.object.push_back(0);
    s.frame_index.push_back(i % (n / 2));
    s.touch_frame.push_back(2);
    s.time_s.push_back(0.04 * (i % (n / 2)));
    s.gaze_valid.push_back(static_cast<std::uint8_t>(i % 2));
    s.gaze_rel.row(i) << 1.5f * i, -0.5f * i;
    s.vr_hand.row(i).setConstant(10.0f + i);
    s.vr_gaze.row(i).setConstant(-3.0f * i);
  }
  s.image.assign(static_cast<std::size_t>(n * 4 * 4 * 3), 7);
  s.hand_crop.assign(static_cast<std::size_t>(n * 2 * 2 * 3), 9);
  return s;
}

struct Templates {
  fs::path dir;
  std::array<Tree, 3> trees;  // session, model, grasp samples
};

const Templates& GetTemplates() {
  static const Templates templates = [] {
    Templates t;
    t.dir = handpose::fuzz::WriteInput(nullptr, 0, "h5-templates.marker").parent_path() / "h5-templates";
    fs::create_directories(t.dir);
    handpose::Provenance provenance;
    provenance.tool = "fuzz";
    provenance.config_toml = "seed = 1\n";
    const auto set = TemplateSession();
    handpose::estimation::WriteSession(t.dir / "session.h5", set, provenance);
    handpose::estimation::EncoderFitOptions fit;
    fit.encoding = handpose::estimation::Encoding::kLinear;
    auto model = handpose::estimation::TrainEncodingModel(set, fit);
    model.provenance = provenance;
    handpose::estimation::WriteEstimationModel(t.dir / "model.h5", model);
    auto samples = TemplateGraspSamples();
    samples.provenance = provenance;
    handpose::io::WriteGraspSamples(t.dir / "samples.h5", samples);
    t.trees[0] = ReadTree(t.dir / "session.h5");
    t.trees[1] = ReadTree(t.dir / "model.h5");
    t.trees[2] = ReadTree(t.dir / "samples.h5");
    return t;
  }();
  return templates;
}

// ---- the mutation program

class Program {
 public:
  Program(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool done() const { return pos_ >= size_; }
  std::uint8_t Byte() { return pos_ < size_ ? data_[pos_++] : 0; }
  std::uint16_t Word() { return static_cast<std::uint16_t>(Byte() | (Byte() << 8)); }
  std::string Text() {
    const std::size_t length = std::min<std::size_t>(Byte() % 24, size_ - std::min(pos_, size_));
    std::string s(reinterpret_cast<const char*>(data_ + pos_), length);
    pos_ += length;
    return s;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

double SpecialNumber(std::uint8_t which, std::uint16_t raw) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const std::array<double, 14> specials = {std::nan(""), kInf, -kInf, -1.0, 0.0, 1e300, -1e300,
                                           2147483647.0, 2147483648.0, -2147483649.0, 9.3e18, -9.3e18,
                                           1e-300, 127.0};
  if (which % 16 < specials.size()) return specials[which % 16];
  return static_cast<double>(static_cast<std::int16_t>(raw));
}

void MutateValue(Value& v, std::uint8_t op, Program& p) {
  switch (op % 7) {
    case 0: {  // one extent changes (0..300)
      if (v.dims.empty()) v.dims.push_back(1);
      v.dims[p.Byte() % v.dims.size()] = p.Word() % 301;
      break;
    }
    case 1: {  // the rank changes: flattened, one axis more, or a scalar
      const std::uint8_t how = p.Byte() % 3;
      const auto n = static_cast<hsize_t>(Elements(v.dims));
      if (how == 0) v.dims = {n};
      else if (how == 1) v.dims.push_back(1);
      else v.dims.clear();
      break;
    }
    case 2: {  // another element kind
      v.kind = static_cast<Kind>(p.Byte() % static_cast<std::uint8_t>(Kind::kCount));
      if (v.kind == Kind::kString && v.strings.empty())
        for (double x : v.numbers) v.strings.push_back(std::to_string(x));
      if (v.kind != Kind::kString && v.numbers.empty())
        for (const std::string& s : v.strings) v.numbers.push_back(static_cast<double>(s.size()));
      break;
    }
    case 3:    // one element gets a hostile number
    case 4: {
      Normalize(v);
      const std::uint16_t at = p.Word();
      const std::uint8_t which = p.Byte();
      const std::uint16_t raw = p.Word();
      if (!v.numbers.empty()) v.numbers[at % v.numbers.size()] = SpecialNumber(which, raw);
      break;
    }
    case 5: {  // one string element replaced by input bytes (any bytes, also invalid UTF-8)
      Normalize(v);
      const std::uint16_t at = p.Word();
      const std::string text = p.Text();
      if (!v.strings.empty()) v.strings[at % v.strings.size()] = text;
      break;
    }
    default: {  // every element the same hostile number
      const double x = SpecialNumber(p.Byte(), p.Word());
      std::fill(v.numbers.begin(), v.numbers.end(), x);
      break;
    }
  }
  Normalize(v);
}

void Mutate(Tree& tree, Program& p) {
  for (int step = 0; step < 12 && !p.done() && !tree.empty(); ++step) {
    const std::uint8_t op = p.Byte();
    Node& node = tree[p.Byte() % tree.size()];
    switch (op % 6) {
      case 0:  // a dataset or group disappears (its children stay, under a re-created parent)
        if (node.path != "/") tree.erase(tree.begin() + (&node - tree.data()));
        break;
      case 1:
      case 2:
        if (!node.is_group) MutateValue(node.value, p.Byte(), p);
        break;
      case 3:  // an attribute disappears
        if (!node.attributes.empty()) node.attributes.erase(node.attributes.begin() + p.Byte() % node.attributes.size());
        break;
      case 4:  // an attribute changes value, kind or shape
        if (!node.attributes.empty()) MutateValue(node.attributes[p.Byte() % node.attributes.size()].value, p.Byte(), p);
        break;
      default: {  // a dataset takes another one's contents (shape, kind and values)
        Node& other = tree[p.Byte() % tree.size()];
        if (!node.is_group && !other.is_group) node.value = other.value;
        break;
      }
    }
  }
}

}  // namespace

#ifdef HANDPOSE_LIBFUZZER
// The templates are written before libFuzzer starts its per-input clock: on a starved,
// niced campaign the first input otherwise spent > 10 s of wall time writing them and was
// reported as a timeout (an input that is empty, at that).
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  (void)GetTemplates();
  return 0;
}
#endif

HANDPOSE_FUZZ_TARGET(h5_files) {
  static const bool quiet = (H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr), true);
  (void)quiet;
  const Templates& templates = GetTemplates();
  Program program(data, size);
  const std::uint8_t which = program.Byte();
  Tree tree = templates.trees[which % 3];
  Mutate(tree, program);
  const fs::path path = templates.dir / "input.h5";
  if (!WriteTree(tree, path)) {
    if (size > 1) return 0;
    std::fprintf(stderr, "fuzz h5_files: HDF5 refused the unmutated template %u\n", which % 3u);
    std::abort();
  }
  const auto read = [&] {
    switch (which % 3) {
      case 0: handpose::estimation::ReadSession(path).CheckConsistent(path.string()); break;
      case 1: (void)handpose::estimation::ReadEstimationModel(path).MakeEstimator(); break;
      default: {
        handpose::io::ReadGraspOptions options;
        options.images = (which & 8) == 0;
        (void)handpose::io::ReadGraspSamples(path, options);
      }
    }
  };
  if (size <= 1) {
    // No mutation: the round trip through the Tree must give a file the reader accepts,
    // or every mutated input would be rejected for the template's fault, not its own.
    try {
      read();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fuzz h5_files: the unmutated template %u is rejected: %s\n", which % 3u, e.what());
      std::abort();
    }
    return 0;
  }
  handpose::fuzz::Expect(read);
  return 0;
}
