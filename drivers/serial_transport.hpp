// SerialTransport: a real serial port (USB-serial adapter, on-board UART) through libserialport.
// Note: libserialport 0.1.1 cannot open pseudo-terminals on Linux (sp_get_port_by_name needs a
// sysfs entry; sp_open issues ioctls ptys refuse): use TtyTransport for those
// (open_transport() picks it automatically).
//
// Exclusive use: the port lock (port_lock.hpp, key: the resolved device path) is taken before
// sp_open, and TIOCEXCL is set on the descriptor (cleared before sp_close): a second rig process
// gets ErrorKind::busy with the holder's PID, any other program EBUSY.
//
// Ownership: owns the sp_port and the lock from open() until close().
// Blocking: open() does not block; write() blocks in sp_blocking_write for at most its timeout;
//   read() waits in sp_wait for at most its timeout and then reads what is there without blocking.
// Threading: one reader + one writer thread (libserialport keeps no per-call shared state
//   between sp_nonblocking_read and sp_blocking_write on Linux; the read wait uses its own
//   event set).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "drivers/transport.hpp"

namespace drivers {

enum class Parity { none, odd, even };
enum class FlowControl { none, rts_cts, xon_xoff };

struct SerialSettings {
  unsigned baud = 115200;
  unsigned data_bits = 8;
  Parity parity = Parity::none;
  unsigned stop_bits = 1;
  FlowControl flow = FlowControl::none;
};

std::string to_string(const SerialSettings& s);  // e.g. "115200 8N1, no flow control"

class SerialTransport final : public Transport {
 public:
  explicit SerialTransport(std::string port_name, SerialSettings settings = {});
  ~SerialTransport() override;

  OpenResult open() override;
  void close() noexcept override;
  bool is_open() const noexcept override;
  IoResult write(std::span<const std::uint8_t> bytes, int timeout_ms) override;
  IoResult read(std::span<std::uint8_t> buffer, int timeout_ms) override;
  std::string describe() const override;

 private:
  struct Impl;
  std::string name_;
  SerialSettings settings_;
  std::unique_ptr<Impl> impl_;
};

// Does libserialport know this port (i.e. could SerialTransport open it)?
bool serial_port_known(const std::string& port_name);

struct SerialPortInfo {
  std::string name;            // e.g. /dev/ttyUSB0
  std::string transport;       // "usb", "native", "bluetooth"
  std::string description;
  int usb_vendor_id = -1, usb_product_id = -1;  // -1: not a USB port
  std::string usb_serial, usb_manufacturer, usb_product;
};

// Lists the serial ports libserialport sees (none is not an error).
Expected<std::vector<SerialPortInfo>, Error> list_serial_ports();

}  // namespace drivers
