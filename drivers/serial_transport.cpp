#include "drivers/serial_transport.hpp"

#include <libserialport.h>
#include <sys/ioctl.h>

#include <cerrno>

#include <fmt/format.h>

#include "drivers/port_lock.hpp"

namespace drivers {

struct SerialTransport::Impl {
  sp_port* port = nullptr;
  sp_event_set* rx_events = nullptr;
  PortLock lock;  // one rig process per port (port_lock.hpp)
  int exclusive_fd = -1;  // the descriptor we set TIOCEXCL on (cleared again before sp_close)
};

namespace {

std::string sp_message(const char* op, sp_return rc) {
  switch (rc) {
    case SP_ERR_ARG: return fmt::format("{}: invalid argument", op);
    case SP_ERR_MEM: return fmt::format("{}: out of memory", op);
    case SP_ERR_SUPP: return fmt::format("{}: not supported by this port", op);
    case SP_ERR_FAIL: {
      char* msg = sp_last_error_message();
      std::string text = fmt::format("{}: {}", op, msg ? msg : "failed");
      sp_free_error_message(msg);
      return text;
    }
    default: return fmt::format("{}: error {}", op, static_cast<int>(rc));
  }
}

ErrorKind kind_of_open_failure(int err) {
  switch (err) {
    case ENOENT:
    case ENODEV:
    case ENXIO: return ErrorKind::not_found;
    case EBUSY: return ErrorKind::busy;
    case EACCES:
    case EPERM: return ErrorKind::permission;
    default: return ErrorKind::io;
  }
}

std::string str(const char* s) { return s ? s : ""; }

}  // namespace

std::string to_string(const SerialSettings& s) {
  const char parity = s.parity == Parity::none ? 'N' : s.parity == Parity::odd ? 'O' : 'E';
  const char* flow = s.flow == FlowControl::none      ? "no flow control"
                     : s.flow == FlowControl::rts_cts ? "RTS/CTS"
                                                      : "XON/XOFF";
  return fmt::format("{} {}{}{}, {}", s.baud, s.data_bits, parity, s.stop_bits, flow);
}

SerialTransport::SerialTransport(std::string port_name, SerialSettings settings)
    : name_(std::move(port_name)), settings_(settings), impl_(std::make_unique<Impl>()) {}

SerialTransport::~SerialTransport() { close(); }

OpenResult SerialTransport::open() {
  if (is_open()) return {};
  // The lock comes before sp_open: opening the port can already disturb a board in use (DTR).
  auto lock = PortLock::acquire(device_lock_key(name_), name_);
  if (!lock) return unexpected(lock.error());
  sp_port* port = nullptr;
  if (sp_get_port_by_name(name_.c_str(), &port) != SP_OK) {
    return unexpected(make_error(ErrorKind::not_found,
                                 fmt::format("serial port {} not found (libserialport does not list it; a "
                                             "pseudo-terminal needs pty:{})",
                                             name_, name_)));
  }
  errno = 0;
  if (const sp_return rc = sp_open(port, SP_MODE_READ_WRITE); rc != SP_OK) {
    const int err = errno;
    const std::string msg = sp_message("open", rc);
    sp_free_port(port);
    const ErrorKind kind = kind_of_open_failure(err);
    const char* hint = kind == ErrorKind::busy         ? " (another program has it open exclusively: TIOCEXCL)"
                       : kind == ErrorKind::permission ? " (is the user in the dialout group?)"
                                                       : "";
    return unexpected(make_error(kind, fmt::format("cannot open serial port {}: {}{}", name_, msg, hint)));
  }
  // Exclusive: any further open(2) of this tty fails with EBUSY (except for root), whatever
  // program or user tries - the lock file only stops other rig processes of this user.
  int fd = -1;
  if (sp_get_port_handle(port, &fd) == SP_OK && fd >= 0 && ::ioctl(fd, TIOCEXCL) != 0) fd = -1;
  auto fail_config = [&](const char* what, sp_return rc) {
    const std::string msg = sp_message(what, rc);
    if (fd >= 0) ::ioctl(fd, TIOCNXCL);
    sp_close(port);
    sp_free_port(port);
    return unexpected(make_error(ErrorKind::bad_config,
                                 fmt::format("serial port {} refused {} ({}): {}", name_, what, to_string(settings_), msg)));
  };
  const sp_parity parity = settings_.parity == Parity::none  ? SP_PARITY_NONE
                           : settings_.parity == Parity::odd ? SP_PARITY_ODD
                                                             : SP_PARITY_EVEN;
  const sp_flowcontrol flow = settings_.flow == FlowControl::none      ? SP_FLOWCONTROL_NONE
                              : settings_.flow == FlowControl::rts_cts ? SP_FLOWCONTROL_RTSCTS
                                                                       : SP_FLOWCONTROL_XONXOFF;
  if (auto rc = sp_set_baudrate(port, static_cast<int>(settings_.baud)); rc != SP_OK) return fail_config("the baud rate", rc);
  if (auto rc = sp_set_bits(port, static_cast<int>(settings_.data_bits)); rc != SP_OK) return fail_config("the data bits", rc);
  if (auto rc = sp_set_parity(port, parity); rc != SP_OK) return fail_config("the parity", rc);
  if (auto rc = sp_set_stopbits(port, static_cast<int>(settings_.stop_bits)); rc != SP_OK) return fail_config("the stop bits", rc);
  if (auto rc = sp_set_flowcontrol(port, flow); rc != SP_OK) return fail_config("the flow control", rc);
  sp_event_set* events = nullptr;
  if (auto rc = sp_new_event_set(&events); rc != SP_OK) return fail_config("an event set", rc);
  if (auto rc = sp_add_port_events(events, port, SP_EVENT_RX_READY); rc != SP_OK) {
    sp_free_event_set(events);
    return fail_config("RX events", rc);
  }
  sp_flush(port, SP_BUF_BOTH);  // bytes from before we opened are not ours
  impl_->port = port;
  impl_->rx_events = events;
  impl_->exclusive_fd = fd;
  impl_->lock = std::move(*lock);
  return {};
}

void SerialTransport::close() noexcept {
  if (!impl_ || !impl_->port) return;
  sp_free_event_set(impl_->rx_events);
  if (impl_->exclusive_fd >= 0) ::ioctl(impl_->exclusive_fd, TIOCNXCL);
  impl_->exclusive_fd = -1;
  sp_close(impl_->port);
  sp_free_port(impl_->port);
  impl_->port = nullptr;
  impl_->rx_events = nullptr;
  impl_->lock.release();
}

bool SerialTransport::is_open() const noexcept { return impl_ && impl_->port; }

IoResult SerialTransport::write(std::span<const std::uint8_t> bytes, int timeout_ms) {
  if (!is_open()) return IoResult::error("serial port " + name_ + " not open");
  // timeout 0 means "block forever" to libserialport; ours means "poll": use the non-blocking call.
  const int rc = timeout_ms > 0 ? sp_blocking_write(impl_->port, bytes.data(), bytes.size(), static_cast<unsigned>(timeout_ms))
                                : sp_nonblocking_write(impl_->port, bytes.data(), bytes.size());
  if (rc < 0) return IoResult::error(sp_message("write", static_cast<sp_return>(rc)));
  const auto n = static_cast<std::size_t>(rc);
  return n == bytes.size() ? IoResult::data(n) : IoResult::timed_out(n);
}

IoResult SerialTransport::read(std::span<std::uint8_t> buffer, int timeout_ms) {
  if (!is_open()) return IoResult::error("serial port " + name_ + " not open");
  int rc = sp_nonblocking_read(impl_->port, buffer.data(), buffer.size());
  if (rc == 0 && timeout_ms > 0) {
    if (const sp_return w = sp_wait(impl_->rx_events, static_cast<unsigned>(timeout_ms)); w != SP_OK)
      return IoResult::error(sp_message("wait", w));
    rc = sp_nonblocking_read(impl_->port, buffer.data(), buffer.size());
  }
  if (rc < 0) {
    // A USB adapter pulled out shows up as a failed read: the line is gone.
    const std::string msg = sp_message("read", static_cast<sp_return>(rc));
    return errno == EIO || errno == ENXIO || errno == ENODEV ? IoResult::closed(msg) : IoResult::error(msg);
  }
  return rc > 0 ? IoResult::data(static_cast<std::size_t>(rc)) : IoResult::timed_out();
}

std::string SerialTransport::describe() const { return fmt::format("serial {} @{}", name_, to_string(settings_)); }

bool serial_port_known(const std::string& port_name) {
  sp_port* port = nullptr;
  if (sp_get_port_by_name(port_name.c_str(), &port) != SP_OK) return false;
  sp_free_port(port);
  return true;
}

Expected<std::vector<SerialPortInfo>, Error> list_serial_ports() {
  sp_port** ports = nullptr;
  const sp_return rc = sp_list_ports(&ports);
  if (rc != SP_OK) return unexpected(make_error(ErrorKind::io, sp_message("listing serial ports", rc)));
  std::vector<SerialPortInfo> out;
  for (sp_port** p = ports; p && *p; ++p) {
    SerialPortInfo info;
    info.name = str(sp_get_port_name(*p));
    info.description = str(sp_get_port_description(*p));
    switch (sp_get_port_transport(*p)) {
      case SP_TRANSPORT_USB: {
        info.transport = "usb";
        int vid = -1, pid = -1;
        if (sp_get_port_usb_vid_pid(*p, &vid, &pid) == SP_OK) {
          info.usb_vendor_id = vid;
          info.usb_product_id = pid;
        }
        info.usb_serial = str(sp_get_port_usb_serial(*p));
        info.usb_manufacturer = str(sp_get_port_usb_manufacturer(*p));
        info.usb_product = str(sp_get_port_usb_product(*p));
        break;
      }
      case SP_TRANSPORT_BLUETOOTH: info.transport = "bluetooth"; break;
      default: info.transport = "native"; break;
    }
    out.push_back(std::move(info));
  }
  sp_free_port_list(ports);
  return out;
}

}  // namespace drivers
