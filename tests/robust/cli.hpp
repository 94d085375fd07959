// The real `rig` binary run as a user would (fork + exec through /bin/sh), in a fresh folder per
// test, plus a small results database made by a real run against the spawned emulator.
#pragma once

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include "../common/rate_waiver.hpp"

namespace robust {

namespace fs = std::filesystem;

inline std::string rig_exe() {
  const char* other = std::getenv("RIG_TEST_RIG");  // e.g. an older main's build, to see a test fail there
  return other && *other ? other : RIG_EXE;
}

inline std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Cmd {
  int code = -1;
  std::string out, err;
  std::string all() const { return out + err; }
};

class Workdir {
 public:
  Workdir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("rig-robust-" + std::to_string(::getpid()) + "-" + (info ? std::string(info->name()) : "suite"));
    fs::remove_all(path_);
    fs::create_directories(path_);
    ::chmod(path_.c_str(), 0755);
  }
  ~Workdir() {
    std::error_code ec;
    fs::permissions(path_, fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const fs::path& path() const { return path_; }

  // `rig ARGS` (ARGS as shell words) in this folder; stdout and stderr captured apart.
  Cmd rig(const std::string& args, const std::string& prefix = "") const {
    return sh(prefix + quote(rig_exe()) + " " + args);
  }
  Cmd sh(const std::string& command) const {
    const std::string out = file(".cmd.out"), err = file(".cmd.err");
    const std::string full = "cd " + quote(path_.string()) + " && " + command + " >" + quote(out) + " 2>" + quote(err);
    const int status = std::system(full.c_str());
    Cmd c;
    c.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    c.out = slurp(out);
    c.err = slurp(err);
    fs::remove(out);
    fs::remove(err);
    return c;
  }
  void write(const std::string& name, const std::string& text) const {
    std::ofstream(file(name), std::ios::binary) << text;
  }

 private:
  fs::path path_;
};

// A short synthesized scenario the emulator passes (2000 samples, ~0.2 s).
inline std::string tiny_scenario(const std::string& name = "tiny", const std::string& extra_source = "") {
  return "name = \"" + name +
         "\"\n[source]\nkind = \"synth\"\nmodel = \"paper\"\nsamples = 2000\nseed = 7\nrate_hz = 100.0\nbias = 2.4899\n" +
         extra_source +
         "[filter]\nform = \"paper\"\nmodel = \"paper\"\nq = \"model\"\nr_over_q = 100.0\n"
         "[acceptance]\n" + test_common::with_rate_waiver("variance_reduction_min = 1.0\n");
}

inline std::string emulator_flag() { return std::string(" --emulator ") + quote(RIG_EMULATOR); }

// A results database holding one passed run with its streams, made by `rig run` in `dir`.
inline void make_database(const Workdir& dir, const std::string& db = "v.sqlite") {
  dir.write("tiny.toml", tiny_scenario());
  const Cmd r = dir.rig("run tiny.toml --db " + db + emulator_flag());
  ASSERT_EQ(r.code, 0) << r.all();
}

// Bytes and modification time of a file, to prove a command left it alone.
struct Snapshot {
  std::string bytes;
  std::int64_t mtime_ns = -1;
  bool exists = false;
  static Snapshot of(const std::string& path) {
    Snapshot s;
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) return s;
    s.exists = true;
    s.mtime_ns = static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec;
    s.bytes = slurp(path);
    return s;
  }
  bool operator==(const Snapshot& o) const { return exists == o.exists && mtime_ns == o.mtime_ns && bytes == o.bytes; }
};

}  // namespace robust
