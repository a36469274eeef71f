// Replays committed inputs through the fuzz targets' entry points, in every
// build (ctest: fuzz/<target>): `handpose-fuzz-replay TARGET PATH...`, each PATH
// a file or a folder of files. A crash or a finding aborts; 0 when all pass.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "fuzz_target.hpp"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s TARGET PATH...\ntargets: %s\n", argv[0], handpose::fuzz::Names().c_str());
    return 2;
  }
  const handpose::fuzz::Entry entry = handpose::fuzz::Find(argv[1]);
  if (entry == nullptr) {
    std::fprintf(stderr, "%s: unknown target %s (targets: %s)\n", argv[0], argv[1], handpose::fuzz::Names().c_str());
    return 2;
  }
  std::vector<fs::path> files;
  for (int i = 2; i < argc; ++i) {
    if (fs::is_directory(argv[i])) {
      for (const auto& e : fs::recursive_directory_iterator(argv[i]))
        if (e.is_regular_file()) files.push_back(e.path());
    } else if (fs::is_regular_file(argv[i])) {
      files.emplace_back(argv[i]);
    } else {
      std::fprintf(stderr, "%s: %s: no such file or folder\n", argv[0], argv[i]);
      return 2;
    }
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::printf("%s: %s (%zu bytes)\n", argv[1], f.filename().c_str(), bytes.size());
    std::fflush(stdout);
    entry(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  }
  handpose::fuzz::RemoveScratch();
  std::printf("%s: %zu inputs replayed\n", argv[1], files.size());
  return 0;
}
