#include "rig/support/input_limits.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

#include "rig/support/errors.hpp"

namespace rig {

std::uint64_t check_input_file(const std::string& path, std::uint64_t max_bytes, const std::string& what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw InputError(path, errno == ENOENT ? std::string("file not found") : fmt::format("cannot read: {}", std::strerror(errno)));
  if (S_ISDIR(st.st_mode)) throw InputError(path, "is a directory, not a file");
  if (!S_ISREG(st.st_mode))
    throw InputError(path, fmt::format("not a regular file: a device, FIFO or socket has no size to check against the "
                                       "{} limit of {} MiB (copy it to a file first)",
                                       what, max_bytes >> 20));
  const auto size = static_cast<std::uint64_t>(st.st_size);
  if (size > max_bytes)
    throw InputError(path, fmt::format("{} bytes: more than the {} limit of {} bytes ({} MiB)", size, what, max_bytes,
                                       max_bytes >> 20));
  if (::access(path.c_str(), R_OK) != 0) throw InputError(path, fmt::format("not readable: {}", std::strerror(errno)));
  return size;
}

}  // namespace rig
