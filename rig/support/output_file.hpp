// Output files that cannot destroy anything: every command checks all its output paths before it
// writes any, and writes each through a temporary file that is renamed into place when complete.
//
//   rig::OutputCheck()
//       .database(o.db)                      // the results database, its -wal and -shm
//       .input("--model", o.model)           // files the command reads
//       .output("--out", o.out)              // files it writes
//       .verify();                           // throws rig::InputError (exit 2) naming both flags
//   rig::write_output_file("--out", o.out, text);   // or AtomicOutput for streamed writes
//
// Two paths are the same file when they resolve (through symlinks, and hard links: the same
// device and inode) to one file, or, for a file that does not exist yet, to the same name in the
// same folder (the folder compared by device and inode). Documented in docs/database.md.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace rig {

class OutputCheck {
 public:
  // The results database at `path`: it, `path-wal` and `path-shm` are never written.
  OutputCheck& database(const std::string& path, std::string flag = "--db");
  // A file the command reads (an empty path is ignored).
  OutputCheck& input(std::string flag, const std::string& path);
  // A file the command writes (an empty path is ignored; "-" is stdout and not checked).
  OutputCheck& output(std::string flag, const std::string& path);
  // Throws rig::InputError when an output is a protected file or another output, is a
  // directory, or lies in a folder that does not exist.
  void verify() const;

 private:
  struct Entry {
    std::string flag, path, role;  // role: "the results database", "its write-ahead log", "an input", ...
  };
  std::vector<Entry> protected_;
  std::vector<Entry> outputs_;
};

// A file written whole or not at all: the bytes go to a temporary file in the destination's
// folder (".tmp-XXXXXXXX-NAME", ending in NAME so tools that look at the extension still work;
// created exclusively with mode 0666 minus the umask) that commit()
// fsyncs and renames over the destination. A destination that is a symlink has its target
// replaced. Until commit() the destination is untouched; the destructor removes an uncommitted
// temporary file.
class AtomicOutput {
 public:
  AtomicOutput(std::string flag, std::string path);
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;
  ~AtomicOutput();

  const std::string& temp_path() const { return temp_; }  // for writers that take a path
  const std::string& path() const { return path_; }        // the destination, as given
  std::FILE* file();                                       // the open temporary file
  void write(std::string_view bytes);
  // Flushes, fsyncs, closes and renames; throws rig::InputError naming the flag and the path.
  void commit();

 private:
  [[noreturn]] void fail(const std::string& why) const;
  std::string flag_, path_, target_, temp_;
  std::FILE* file_ = nullptr;
  bool committed_ = false;
};

// AtomicOutput of `bytes`.
void write_output_file(const std::string& flag, const std::string& path, std::string_view bytes);

}  // namespace rig
