#include "rig/core/scenario_set.hpp"

#include <algorithm>
#include <fstream>
#include <set>
#include <string>

#include <fmt/format.h>

#include "rig/support/errors.hpp"

namespace rig::core {
namespace {

namespace fs = std::filesystem;

struct Collector {
  std::vector<fs::path> files;
  std::set<fs::path> seen;         // canonical paths of scenario files taken
  std::vector<fs::path> suites;    // the suites being read (a cycle is an error)

  std::size_t reached = 0;         // scenario files reached, repeats included

  void take(const fs::path& file) {
    ++reached;
    std::error_code ec;
    fs::path key = fs::weakly_canonical(file, ec);
    if (ec) key = fs::absolute(file);
    if (seen.insert(key).second) files.push_back(file);
  }

  void folder(const fs::path& dir, int depth) {
    if (depth > 32) throw InputError(dir.string(), "folders nested more than 32 deep");
    std::vector<fs::directory_entry> entries;
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) entries.push_back(*it);
    if (ec) throw InputError(dir.string(), "cannot read the folder: " + ec.message());
    std::sort(entries.begin(), entries.end(),
              [](const fs::directory_entry& a, const fs::directory_entry& b) { return a.path().filename() < b.path().filename(); });
    for (const auto& e : entries) {
      const std::string name = e.path().filename().string();
      if (name.empty() || name[0] == '.') continue;
      std::error_code sec;
      if (e.is_directory(sec)) {
        if (!e.is_symlink(sec)) folder(e.path(), depth + 1);
      } else if (e.is_regular_file(sec)) {
        if (e.path().extension() == ".toml") take(e.path());
        else if (e.path().extension() == ".suite") suite(e.path(), depth + 1);
      }
    }
  }

  void suite(const fs::path& file, int depth) {
    std::error_code ec;
    const fs::path key = fs::weakly_canonical(file, ec);
    if (std::find(suites.begin(), suites.end(), key) != suites.end())
      throw InputError(file.string(), "the suite lists itself (through the suites it lists)");
    std::ifstream in(file);
    if (!in) throw InputError(file.string(), "cannot read the suite file");
    suites.push_back(key);
    std::string line;
    std::size_t number = 0;
    while (std::getline(in, line)) {
      ++number;
      if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
      const auto first = line.find_first_not_of(" \t\r");
      if (first == std::string::npos) continue;
      const auto last = line.find_last_not_of(" \t\r");
      const fs::path listed = line.substr(first, last - first + 1);
      const fs::path path = listed.is_absolute() ? listed : file.parent_path() / listed;
      try {
        one(path, depth + 1);
      } catch (const InputError& e) {
        throw InputError(file.string(), number, listed.string(), e.reason());
      }
    }
    suites.pop_back();
  }

  void one(const fs::path& path, int depth) {
    std::error_code ec;
    if (fs::is_directory(path, ec)) {
      const std::size_t before = reached;
      folder(path, depth);
      if (reached == before)
        throw InputError(path.string(), "the folder holds no *.toml scenario or *.suite");
    } else if (fs::is_regular_file(path, ec)) {
      if (path.extension() == ".suite") suite(path, depth);
      else take(path);
    } else {
      throw InputError(path.string(), "no such scenario file, suite or folder");
    }
  }
};

}  // namespace

std::vector<fs::path> collect_scenario_files(const std::vector<fs::path>& args) {
  Collector c;
  for (const auto& a : args) c.one(a, 0);
  return c.files;
}

}  // namespace rig::core
