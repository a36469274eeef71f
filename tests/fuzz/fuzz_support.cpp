#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <typeinfo>

#include "fuzz_target.hpp"
#include "handpose/core/error.hpp"

namespace handpose::fuzz {
namespace {

std::map<std::string, Entry>& Registry() {
  static std::map<std::string, Entry> r;
  return r;
}

// Path + record + expectation + ~100 quoted characters fit easily; a message
// echoing file content does not.
constexpr std::size_t kMaxMessageChars = 1000;

std::filesystem::path ScratchDir() {
  const char* tmp = std::getenv("TMPDIR");
  return std::filesystem::path(tmp && *tmp ? tmp : "/tmp") / ("handpose-fuzz-" + std::to_string(::getpid()));
}

}  // namespace

bool Register(const char* name, Entry entry) {
  Registry()[name] = entry;
  return true;
}

Entry Find(const std::string& name) {
  const auto it = Registry().find(name);
  return it == Registry().end() ? nullptr : it->second;
}

std::string Names() {
  std::string out;
  for (const auto& [name, entry] : Registry()) out += (out.empty() ? "" : " ") + name;
  return out;
}


void RemoveScratch() {
  std::error_code ec;
  std::filesystem::remove_all(ScratchDir(), ec);
}

std::filesystem::path WriteInput(const std::uint8_t* data, std::size_t size, const std::string& leaf) {
  static const std::filesystem::path dir = [] {
    std::filesystem::path d = ScratchDir();
    std::filesystem::create_directories(d);
    return d;
  }();
  const std::filesystem::path path = dir / leaf;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write the scratch input %s\n", path.c_str());
    std::abort();
  }
  return path;
}

void Expect(const std::function<void()>& read) {
  try {
    read();
  } catch (const handpose::Error& e) {
    const std::string what = e.what();
    if (what.size() > kMaxMessageChars) {
      std::fprintf(stderr, "fuzz finding: a %zu-character error message (limit %zu): %.300s...\n", what.size(),
                   kMaxMessageChars, what.c_str());
      std::abort();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz finding: %s escaped the reader: %.300s\n", typeid(e).name(), e.what());
    std::abort();
  }
}

}  // namespace handpose::fuzz
