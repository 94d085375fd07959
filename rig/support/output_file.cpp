#include "rig/support/output_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <optional>

#include <fmt/format.h>

#include "rig/support/errors.hpp"

namespace rig {
namespace {

std::string dirname_of(const std::string& p) {
  const auto slash = p.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return p.substr(0, slash);
}
std::string basename_of(const std::string& p) {
  const auto slash = p.find_last_of('/');
  return slash == std::string::npos ? p : p.substr(slash + 1);
}

// `path` with every symlink of its last component followed (a dangling link gives its target,
// which writing would create). Folders on the way are left to stat(), which follows them.
std::string follow_symlinks(const std::string& path, const std::string& flag) {
  std::string p = path;
  for (int hops = 0; hops < 40; ++hops) {
    struct stat st {};
    if (::lstat(p.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return p;
    std::string target(static_cast<std::size_t>(st.st_size > 0 ? st.st_size : 4096), '\0');
    const ssize_t n = ::readlink(p.c_str(), target.data(), target.size());
    if (n < 0) throw InputError(flag, std::nullopt, path, fmt::format("cannot read symlink {}: {}", p, std::strerror(errno)));
    target.resize(static_cast<std::size_t>(n));
    p = (!target.empty() && target[0] == '/') ? target : dirname_of(p) + "/" + target;
  }
  throw InputError(flag, std::nullopt, path, "too many levels of symbolic links");
}

// What a path names: the file (device, inode) when it exists, and always the folder it is in
// (device, inode) and its name there.
struct Identity {
  bool exists = false, is_directory = false;
  dev_t dev = 0;
  ino_t ino = 0;
  bool folder_exists = false;
  dev_t folder_dev = 0;
  ino_t folder_ino = 0;
  std::string name;
};

Identity identify(const std::string& path, const std::string& flag) {
  Identity id;
  const std::string p = follow_symlinks(path, flag);
  struct stat st {};
  if (::stat(p.c_str(), &st) == 0) {
    id.exists = true;
    id.is_directory = S_ISDIR(st.st_mode);
    id.dev = st.st_dev;
    id.ino = st.st_ino;
  }
  id.name = basename_of(p);
  struct stat folder {};
  if (::stat(dirname_of(p).c_str(), &folder) == 0 && S_ISDIR(folder.st_mode)) {
    id.folder_exists = true;
    id.folder_dev = folder.st_dev;
    id.folder_ino = folder.st_ino;
  }
  return id;
}

bool same_file(const Identity& a, const Identity& b) {
  if (a.exists && b.exists && a.dev == b.dev && a.ino == b.ino) return true;
  return a.folder_exists && b.folder_exists && a.folder_dev == b.folder_dev && a.folder_ino == b.folder_ino &&
         !a.name.empty() && a.name == b.name;
}

}  // namespace

OutputCheck& OutputCheck::database(const std::string& path, std::string flag) {
  if (path.empty()) return *this;
  protected_.push_back({flag, path, "the results database"});
  // SQLite names its side files after the path it was given; its unix VFS may also resolve a
  // symlinked database first. Both spellings are protected.
  std::vector<std::string> bases{path};
  try {
    const std::string resolved = follow_symlinks(path, flag);
    if (resolved != path) bases.push_back(resolved);
  } catch (const InputError&) {
  }
  for (const auto& base : bases) {
    protected_.push_back({flag, base + "-wal", "the results database's write-ahead log"});
    protected_.push_back({flag, base + "-shm", "the results database's shared-memory index"});
    protected_.push_back({flag, base + "-journal", "the results database's rollback journal"});
  }
  return *this;
}

OutputCheck& OutputCheck::input(std::string flag, const std::string& path) {
  if (!path.empty() && path != "-") protected_.push_back({std::move(flag), path, "an input of this command"});
  return *this;
}

OutputCheck& OutputCheck::output(std::string flag, const std::string& path) {
  if (!path.empty() && path != "-") outputs_.push_back({std::move(flag), path, "an output of this command"});
  return *this;
}

void OutputCheck::verify() const {
  std::vector<Identity> outs;
  for (const auto& o : outputs_) {
    const Identity id = identify(o.path, o.flag);
    if (id.is_directory) throw InputError(o.flag, std::nullopt, o.path, "is a directory, not a file to write");
    if (id.name.empty() || id.name == "." || id.name == "..")
      throw InputError(o.flag, std::nullopt, o.path, "names a folder, not a file to write");
    if (!id.folder_exists)
      throw InputError(o.flag, std::nullopt, o.path, fmt::format("folder {} does not exist", dirname_of(o.path)));
    for (const auto& p : protected_) {
      if (same_file(id, identify(p.path, p.flag)))
        throw InputError(o.flag, std::nullopt, o.path,
                         fmt::format("is {} ({} {}); refusing to overwrite it", p.role, p.flag, p.path));
    }
    for (std::size_t k = 0; k < outs.size(); ++k)
      if (same_file(id, outs[k]))
        throw InputError(o.flag, std::nullopt, o.path,
                         fmt::format("is the same file as {} {}; give each output its own file", outputs_[k].flag,
                                     outputs_[k].path));
    outs.push_back(id);
  }
}

// ---- AtomicOutput ----

AtomicOutput::AtomicOutput(std::string flag, std::string path) : flag_(std::move(flag)), path_(std::move(path)) {
  if (path_.empty()) fail("no file name given");
  target_ = follow_symlinks(path_, flag_);
  const std::string folder = dirname_of(target_), name = basename_of(target_);
  if (name.empty()) fail("names a folder, not a file to write");
  // Replacing is not writing through: a destination the user may not write stays refused.
  if (::access(target_.c_str(), F_OK) == 0 && ::access(target_.c_str(), W_OK) != 0)
    fail(fmt::format("cannot write: {}", std::strerror(errno)));
  const auto seed = static_cast<unsigned long long>(std::chrono::steady_clock::now().time_since_epoch().count());
  for (unsigned attempt = 0; attempt < 100; ++attempt) {
    const std::string candidate =
        fmt::format("{}/.tmp-{:06x}{:02x}-{}", folder, (seed ^ (static_cast<unsigned long long>(::getpid()) << 20)) & 0xFFFFFF,
                    attempt, name);
    const int fd = ::open(candidate.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0) {
      if (errno == EEXIST) continue;
      fail(fmt::format("cannot create a temporary file in {}: {}", folder, std::strerror(errno)));
    }
    file_ = ::fdopen(fd, "wb");
    if (!file_) {
      ::close(fd);
      ::unlink(candidate.c_str());
      fail(fmt::format("fdopen: {}", std::strerror(errno)));
    }
    temp_ = candidate;
    return;
  }
  fail(fmt::format("cannot create a temporary file in {}: every name tried exists", folder));
}

AtomicOutput::~AtomicOutput() {
  if (file_) std::fclose(file_);
  if (!committed_ && !temp_.empty()) ::unlink(temp_.c_str());
}

void AtomicOutput::fail(const std::string& why) const { throw InputError(flag_, std::nullopt, path_, why); }

std::FILE* AtomicOutput::file() {
  if (!file_) fail("already committed");
  return file_;
}

void AtomicOutput::write(std::string_view bytes) {
  std::FILE* f = file();
  if (!bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size())
    fail(fmt::format("write failed: {}", std::strerror(errno)));
}

void AtomicOutput::commit() {
  std::FILE* f = file();
  file_ = nullptr;
  const bool flushed = std::fflush(f) == 0 && !std::ferror(f);
  const int saved = errno;
  const bool synced = flushed && ::fsync(::fileno(f)) == 0;
  const bool closed = std::fclose(f) == 0;
  if (!flushed || !synced || !closed) fail(fmt::format("write failed: {}", std::strerror(flushed ? errno : saved)));
  if (::rename(temp_.c_str(), target_.c_str()) != 0)
    fail(fmt::format("cannot rename {} into place: {}", temp_, std::strerror(errno)));
  committed_ = true;
}

void write_output_file(const std::string& flag, const std::string& path, std::string_view bytes) {
  AtomicOutput out(flag, path);
  out.write(bytes);
  out.commit();
}

}  // namespace rig
