// hostio::Error: an operating-system call that failed, with its errno and what was being done.
#pragma once

#include <string>
#include <system_error>

namespace hostio {

class Error : public std::system_error {
 public:
  // operation: what failed, e.g. "posix_openpt" or "tcsetattr /dev/pts/3".
  Error(int errno_value, std::string operation)
      : std::system_error(errno_value, std::generic_category(), operation), operation_(std::move(operation)) {}
  const std::string& operation() const noexcept { return operation_; }
  int errno_value() const noexcept { return code().value(); }

 private:
  std::string operation_;
};

}  // namespace hostio
