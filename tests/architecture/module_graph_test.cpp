// docs/architecture.md's module table is the documented dependency graph. It drifted
// from the build once (synth "used Ceres", eval "depended on estimation"), so it is
// checked here against what the build and the code say: the handpose:: targets each
// lib/<module>/CMakeLists.txt links, and the modules whose headers the module's sources
// include. Both must equal the table's "modules" column, and every dependency must come
// earlier in lib/CMakeLists.txt's HANDPOSE_MODULES (the layering).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "testing/testing.hpp"

namespace handpose {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;
using Graph = std::map<std::string, std::set<std::string>>;

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ADD_FAILURE() << "cannot read " << path;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string Join(const std::set<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out.empty() ? "(none)" : out;
}

fs::path Lib() { return testing::SourceDir() / "lib"; }

// HANDPOSE_MODULES in lib/CMakeLists.txt, in order.
std::vector<std::string> ModuleOrder() {
  const std::string text = Slurp(Lib() / "CMakeLists.txt");
  std::smatch m;
  if (!std::regex_search(text, m, std::regex(R"(set\(HANDPOSE_MODULES([^)]*)\))"))) return {};
  std::vector<std::string> order;
  std::istringstream words(m[1].str());
  for (std::string w; words >> w;) order.push_back(w);
  return order;
}

// handpose::X targets named in the module's CMakeLists.txt (its own name and its
// internal targets, handpose::<module>_..., excluded).
std::set<std::string> Linked(const std::string& module) {
  const std::string text = Slurp(Lib() / module / "CMakeLists.txt");
  std::set<std::string> out;
  const std::regex target(R"(handpose::([a-z_]+))");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), target); it != std::sregex_iterator(); ++it) {
    const std::string name = (*it)[1].str();
    if (name != module && name.rfind(module + "_", 0) != 0) out.insert(name);
  }
  return out;
}

// Modules whose public headers (handpose/<X>/...) the module's sources and headers include.
std::set<std::string> Included(const std::string& module) {
  std::set<std::string> out;
  const std::regex include(R"(#\s*include\s*[<"]handpose/([a-z_]+)/)");
  for (const auto& entry : fs::recursive_directory_iterator(Lib() / module)) {
    const std::string ext = entry.path().extension().string();
    if (!entry.is_regular_file() || (ext != ".cpp" && ext != ".hpp" && ext != ".h" && ext != ".c" && ext != ".inc"))
      continue;
    const std::string text = Slurp(entry.path());
    for (auto it = std::sregex_iterator(text.begin(), text.end(), include); it != std::sregex_iterator(); ++it)
      if ((*it)[1].str() != module) out.insert((*it)[1].str());
  }
  return out;
}

// The table's rows: | module | modules | third-party | what |; "—" is no module.
Graph Documented() {
  std::istringstream lines(Slurp(testing::SourceDir() / "docs" / "architecture.md"));
  Graph graph;
  bool in_table = false;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("| module | modules |", 0) == 0) {
      in_table = true;
      continue;
    }
    if (!in_table) continue;
    if (line.rfind("|---", 0) == 0) continue;
    if (line.rfind("|", 0) != 0) break;
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream row(line.substr(1));
    while (std::getline(row, cell, '|')) {
      cell.erase(0, cell.find_first_not_of(' '));
      cell.erase(cell.find_last_not_of(' ') + 1);
      cells.push_back(cell);
    }
    if (cells.size() < 2) continue;
    std::set<std::string>& deps = graph[cells[0]];
    std::istringstream names(cells[1]);
    for (std::string name; std::getline(names, name, ',');) {
      name.erase(0, name.find_first_not_of(' '));
      name.erase(name.find_last_not_of(' ') + 1);
      if (!name.empty() && name != "—") deps.insert(name);
    }
  }
  return graph;
}

TEST(ModuleGraph, TheTableListsEveryModuleAndNothingElse) {
  const std::vector<std::string> order = ModuleOrder();
  ASSERT_FALSE(order.empty()) << "no HANDPOSE_MODULES in lib/CMakeLists.txt";
  const Graph documented = Documented();
  ASSERT_FALSE(documented.empty()) << "no module table in docs/architecture.md";
  std::set<std::string> dirs;
  for (const auto& entry : fs::directory_iterator(Lib()))
    if (entry.is_directory() && fs::exists(entry.path() / "CMakeLists.txt")) dirs.insert(entry.path().filename().string());
  EXPECT_EQ(std::set<std::string>(order.begin(), order.end()), dirs) << "HANDPOSE_MODULES vs the folders of lib/";
  std::set<std::string> rows;
  for (const auto& [module, deps] : documented) rows.insert(module);
  EXPECT_EQ(rows, dirs) << "docs/architecture.md's table vs the folders of lib/";
}

TEST(ModuleGraph, TheTableIsWhatCMakeLinksAndWhatTheCodeIncludes) {
  const Graph documented = Documented();
  for (const std::string& module : ModuleOrder()) {
    const auto row = documented.find(module);
    if (row == documented.end()) continue;  // reported by the test above
    EXPECT_EQ(Linked(module), row->second)
        << module << ": lib/" << module << "/CMakeLists.txt links {" << Join(Linked(module)) << "}, docs/architecture.md says {"
        << Join(row->second) << "}";
    EXPECT_EQ(Included(module), row->second)
        << module << ": its sources include headers of {" << Join(Included(module)) << "}, docs/architecture.md says {"
        << Join(row->second) << "}";
  }
}

TEST(ModuleGraph, EveryDependencyComesEarlierInTheBuildOrder) {
  const std::vector<std::string> order = ModuleOrder();
  const auto position = [&](const std::string& m) { return std::find(order.begin(), order.end(), m) - order.begin(); };
  for (const std::string& module : order)
    for (const std::string& dep : Linked(module)) {
      EXPECT_LT(position(dep), position(module)) << module << " links " << dep << ", which lib/CMakeLists.txt lists after it";
    }
}

TEST(FormatRegistry, FormatNamesAreSpelledOnlyInTheRegistry) {
  // handpose/io/formats.hpp is the one place a file kind's name ("handpose.session") is
  // written; a second spelling elsewhere is how a writer and its reader came to disagree.
  const std::regex literal(R"("handpose\.[a-z_]+")");
  int files = 0;
  for (const char* top : {"lib", "apps"})
    for (const auto& entry : fs::recursive_directory_iterator(testing::SourceDir() / top)) {
      const std::string ext = entry.path().extension().string();
      if (!entry.is_regular_file() || (ext != ".cpp" && ext != ".hpp")) continue;
      if (entry.path().filename() == "formats.hpp") continue;
      ++files;
      std::istringstream lines(Slurp(entry.path()));
      int number = 0;
      for (std::string line; std::getline(lines, line);) {
        ++number;
        const std::string code = line.substr(0, line.find("//"));  // comments may name formats
        std::smatch m;
        if (std::regex_search(code, m, literal))
          ADD_FAILURE() << entry.path() << ":" << number << ": " << m[0] << " spelled outside handpose/io/formats.hpp";
      }
    }
  EXPECT_GT(files, 100);
}

TEST(ModuleGraph, TheCheckSeesADifference) {
  // The parsers above must find real content, or the equality checks compare empty sets.
  EXPECT_TRUE(Linked("sync").count("touch"));
  EXPECT_TRUE(Included("sync").count("mocap"));
  EXPECT_TRUE(Documented().at("eval").count("report"));
  EXPECT_FALSE(Documented().at("eval").count("estimation"));
  EXPECT_TRUE(Documented().at("runtime").empty());
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose
