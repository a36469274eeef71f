// Typed HDF5 files: every handpose dataset (sessions, models, predictions) is written with
// H5Writer and read back with H5Reader. The on-disk contract (row-major arrays, `units`
// attributes, root `format`/`format_version`, the /provenance group) is docs/data-format.md.
// The HDF5 C++ library is not thread-safe: make every call from ONE thread, one writer per file.
#pragma once

#include <H5public.h>  // hsize_t only; H5Cpp.h stays out of client code.

#include <concepts>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "handpose/core/provenance.hpp"

namespace handpose::io {

template <typename T, typename... U>
concept OneOf = (std::same_as<T, U> || ...);
// Element types a numeric dataset or array may hold.
template <typename T>
concept H5Element = OneOf<T, double, float, std::int8_t, std::uint8_t, std::int16_t, std::uint16_t,
                          std::int32_t, std::uint32_t, std::int64_t, std::uint64_t>;
using H5Dims = std::vector<hsize_t>;

// An Eigen matrix/vector/expression. Class test first: WriteVector<int> must not touch Eigen.
template <typename D>
concept EigenDense = std::is_class_v<D> && std::derived_from<D, Eigen::MatrixBase<D>>;

// Names are slash paths from the root ("pose", "/sync/offset_s"); missing parent groups are
// created on write. `units` is stored as a string attribute when non-empty ("in", "rad", "s").
class H5Writer {
 public:
  // Creates a temporary sibling of `path` and stamps root attributes `format` and
  // `format_version`. Throws IoError when the file cannot be created.
  H5Writer(const std::filesystem::path& path, const std::string& format, int format_version);
  ~H5Writer();  // Without Commit() the temporary is deleted and `path` is untouched.
  H5Writer(H5Writer&&) noexcept;
  H5Writer& operator=(H5Writer&&) noexcept;

  // /provenance: string attributes tool, tool_version, git_commit, command_line, created_utc;
  // uint64 attribute seed; string datasets config_toml (scalar), input_paths, input_sha256.
  void WriteProvenance(const Provenance& provenance);

  // Any Eigen matrix or expression of an H5Element scalar (MatrixXd, MatrixXf, MatrixXi, ...),
  // stored rows×cols in row-major order (what h5py/numpy users index as m[row, col]).
  template <EigenDense Derived>
  void WriteMatrix(const std::string& name, const Eigen::MatrixBase<Derived>& m,
                   const std::string& units = "") {
    using Scalar = typename Derived::Scalar;
    static_assert(H5Element<Scalar>, "unsupported element type");
    const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rows = m;
    WriteArray<Scalar>(name, rows.data(),
                       {static_cast<hsize_t>(rows.rows()), static_cast<hsize_t>(rows.cols())}, units);
  }
  template <H5Element T>
  void WriteVector(const std::string& name, const std::vector<T>& v, const std::string& units = "") {
    WriteArray<T>(name, v.data(), {v.size()}, units);
  }
  // An Eigen vector (VectorXd, RowVectorXi, expressions). Taken as `const Derived&`, not
  // `const MatrixBase<Derived>&`: clang instantiates MatrixBase<int> for WriteVector<int>.
  template <EigenDense Derived>
  void WriteVector(const std::string& name, const Derived& v, const std::string& units = "") {
    static_assert(Derived::IsVectorAtCompileTime, "WriteVector needs an Eigen vector");
    const Eigen::Matrix<typename Derived::Scalar, Eigen::Dynamic, 1> values = v;
    WriteArray<typename Derived::Scalar>(name, values.data(), {static_cast<hsize_t>(values.size())},
                                         units);
  }
  void WriteScalar(const std::string& name, double value, const std::string& units = "");
  // `data` is C order (last index fastest), prod(dims) elements; dims {} writes a scalar.
  template <H5Element T>
  void WriteArray(const std::string& name, const T* data, const H5Dims& dims,
                  const std::string& units = "");
  // Variable-length UTF-8 strings (h5py: bytes, or str via .asstr()).
  void WriteStrings(const std::string& name, const std::vector<std::string>& values);

  // Attribute on a dataset or group ("/" is the root); a missing group path is created.
  // Integers are stored as int64, floating point as float64; an existing key is replaced.
  void SetAttr(const std::string& object_path, const std::string& key, const std::string& value);
  void SetAttr(const std::string& object_path, const std::string& key, double value);
  void SetAttr(const std::string& object_path, const std::string& key, std::int64_t value);
  template <std::integral T>  // uint64 values above INT64_MAX are kept, as a uint64 attribute.
  void SetAttr(const std::string& object_path, const std::string& key, T value) {
    if constexpr (std::is_unsigned_v<T> && sizeof(T) == 8) SetAttrU64(object_path, key, value);
    else SetAttr(object_path, key, static_cast<std::int64_t>(value));
  }
  void CreateGroup(const std::string& path);

  // Closes the file and renames it over the final path; the writer is unusable afterwards.
  void Commit();
  const std::filesystem::path& path() const;  // The final path.

 private:
  void SetAttrU64(const std::string& object_path, const std::string& key, std::uint64_t value);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A dataset read whole: dims as stored, data in C order.
template <H5Element T>
struct H5Array {
  H5Dims dims;
  std::vector<T> data;
};

// Every check failure throws InputError "FILE: DATASET: expected X, got Y". Reading converts
// within a dtype class only: any float width to float/double; integers to an integer type that
// holds every stored value (int16 -> int32 is fine, int64 -> int32 or int8 -> uint8 is not).
// Empty `expected_units` skips the units check; -1 skips a size check.
class H5Reader {
 public:
  // Throws IoError for a missing/unreadable file; InputError for a non-HDF5 or truncated file,
  // another `format` than `expected_format`, or format_version > `supported_version`.
  H5Reader(const std::filesystem::path& path, const std::string& expected_format,
           int supported_version);
  ~H5Reader();
  H5Reader(H5Reader&&) noexcept;
  H5Reader& operator=(H5Reader&&) noexcept;

  const std::filesystem::path& path() const;
  const std::string& format() const;
  int format_version() const;

  bool Has(const std::string& name) const;  // A dataset or group.
  bool HasAttr(const std::string& object_path, const std::string& key) const;
  std::vector<std::string> List(const std::string& group = "/") const;  // Child names, sorted.
  H5Dims Dims(const std::string& name) const;
  std::string Units(const std::string& name) const;  // "" when the attribute is absent.

  Eigen::MatrixXd ReadMatrixD(const std::string& name, Eigen::Index expected_cols = -1,
                              const std::string& expected_units = "") const;
  Eigen::MatrixXf ReadMatrixF(const std::string& name, Eigen::Index expected_cols = -1,
                              const std::string& expected_units = "") const;
  Eigen::MatrixXi ReadMatrixI(const std::string& name, Eigen::Index expected_cols = -1,
                              const std::string& expected_units = "") const;
  template <H5Element T>
  std::vector<T> ReadVector(const std::string& name, std::int64_t expected_size = -1,
                            const std::string& expected_units = "") const;
  double ReadScalar(const std::string& name, const std::string& expected_units = "") const;
  // `expected_dims` empty: any shape; otherwise same rank, -1 entries match any extent.
  template <H5Element T>
  H5Array<T> ReadArray(const std::string& name, const std::vector<std::int64_t>& expected_dims = {},
                       const std::string& expected_units = "") const;
  std::vector<std::string> ReadStrings(const std::string& name) const;  // Fixed or variable length.

  std::string ReadAttrString(const std::string& object_path, const std::string& key) const;
  double ReadAttrDouble(const std::string& object_path, const std::string& key) const;
  std::int64_t ReadAttrInt(const std::string& object_path, const std::string& key) const;

  Provenance ReadProvenance() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace handpose::io
