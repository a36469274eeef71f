// The native library as an engine plugin: libhandpose_runtime.so needs nothing of the
// toolkit's heavy stack (ldd / readelf: no libtorch, OpenCV, HDF5, Ceres), the portable copy
// that the Unity package ships needs only libc and libm, both export only the hp_* C ABI,
// and the assembled Unity package holds the binding and that library.
#include <algorithm>
#include <regex>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "testing/testing.hpp"

namespace handpose::runtime {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

// Every library ldd resolves (direct and indirect), by file name.
std::vector<std::string> Ldd(const std::string& so) {
  const auto r = testing::RunProcess({"/usr/bin/ldd", so});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::vector<std::string> libs;
  for (const auto& l : Lines(r.out)) {
    std::istringstream f(l);
    std::string name;
    f >> name;
    if (!name.empty()) libs.push_back(name.substr(name.rfind('/') + 1));
  }
  return libs;
}

std::set<std::string> Needed(const std::string& so) {
  const auto r = testing::RunProcess({"/usr/bin/readelf", "-d", so});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::set<std::string> needed;
  for (const auto& l : Lines(r.out))
    if (l.find("(NEEDED)") != std::string::npos) needed.insert(l.substr(l.find('[') + 1, l.find(']') - l.find('[') - 1));
  return needed;
}

// The functions handpose_runtime.h declares (HP_API ... hp_name(...);).
std::set<std::string> HeaderFunctions() {
  const std::string text = testing::ReadText(HANDPOSE_RUNTIME_HEADER);
  const std::regex decl(R"(HP_API\s+[^;#]*?\b(hp_\w+)\s*\()");
  std::set<std::string> names;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), decl); it != std::sregex_iterator(); ++it)
    names.insert((*it)[1].str());
  return names;
}

// Exactly the header's functions are exported, nothing else.
void ExpectOnlyTheCAbi(const std::string& so) {
  const auto r = testing::RunProcess({"/usr/bin/nm", "-D", "--defined-only", so});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::set<std::string> exported;
  for (const auto& l : Lines(r.out)) exported.insert(l.substr(l.rfind(' ') + 1));
  const auto declared = HeaderFunctions();
  EXPECT_GE(declared.size(), 20u) << "header parse";
  EXPECT_EQ(exported, declared) << so;
}

#ifdef HANDPOSE_SANITIZED_BUILD
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

TEST(NativePackaging, SharedLibraryNeedsNoneOfTheHeavyStack) {
  if (kSanitized) GTEST_SKIP() << "sanitizer build: the library needs the sanitizer runtimes";
  const std::string so = HANDPOSE_RUNTIME_SO;
  const auto libs = Ldd(so);
  ASSERT_FALSE(libs.empty());
  for (const auto& lib : libs)
    for (const char* heavy : {"torch", "c10", "opencv", "hdf5", "ceres", "glog", "gflags", "fmt", "onnx", "protobuf", "gomp"})
      EXPECT_EQ(lib.find(heavy), std::string::npos) << so << " pulls in " << lib;
  // ld-linux (glibc's loader) provides __tls_get_addr for the thread-local error message.
  const std::set<std::string> allowed = {"libstdc++.so.6", "libm.so.6", "libgcc_s.so.1", "libc.so.6", "ld-linux-x86-64.so.2"};
  const auto needed = Needed(so);
  EXPECT_TRUE(needed.count("libc.so.6")) << "readelf parse";
  for (const auto& n : needed) EXPECT_TRUE(allowed.count(n)) << so << " needs " << n;
  ExpectOnlyTheCAbi(so);
}

TEST(NativePackaging, PortableCopyNeedsOnlyLibcAndLibm) {
  const std::string so = HANDPOSE_RUNTIME_PORTABLE_SO;
  if (so.empty()) GTEST_SKIP() << "HANDPOSE_RUNTIME_PORTABLE is off (or a sanitizer build)";
  // ld-linux: the static libstdc++ resolves its thread-local storage through __tls_get_addr.
  const std::set<std::string> allowed = {"libm.so.6", "libc.so.6", "ld-linux-x86-64.so.2"};
  const auto needed = Needed(so);
  EXPECT_FALSE(needed.empty());
  for (const auto& n : needed) EXPECT_TRUE(allowed.count(n)) << so << " needs " << n;
  for (const auto& lib : Ldd(so))
    EXPECT_TRUE(lib.find("libstdc++") == std::string::npos && lib.find("libgcc_s") == std::string::npos) << lib;
  ExpectOnlyTheCAbi(so);
  // No std:: symbol leaks into the dynamic table either (it would clash with the engine's libstdc++).
  const auto r = testing::RunProcess({"/usr/bin/nm", "-D", so});
  EXPECT_EQ(r.out.find("_ZNSt"), std::string::npos);
}

TEST(NativePackaging, UnityPackageHoldsBindingAndLibrary) {
  const std::filesystem::path pkg = HANDPOSE_UNITY_PACKAGE;
  const std::string manifest = testing::ReadText(pkg / "package.json");
  EXPECT_NE(manifest.find("\"name\": \"com.handpose.runtime\""), std::string::npos) << manifest;
  for (const char* f : {"Runtime/Binding/NativeMethods.cs", "Runtime/Binding/Estimator.cs", "Runtime/Binding/HandRig.cs",
                        "Runtime/HandposeEstimator.cs", "Runtime/GraspPredictor.cs", "Runtime/HandRigMapping.cs",
                        "Runtime/Handpose.Runtime.asmdef", "Samples~/TouchHand/TouchHandDemo.cs"})
    EXPECT_TRUE(std::filesystem::exists(pkg / f)) << f;
  const std::string portable = HANDPOSE_RUNTIME_PORTABLE_SO;
  if (!portable.empty()) {
    const auto plugin = pkg / "Runtime/Plugins/Linux/x86_64/libhandpose_runtime.so";
    ASSERT_TRUE(std::filesystem::exists(plugin));
    EXPECT_EQ(testing::ReadText(plugin), testing::ReadText(portable));
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::runtime
