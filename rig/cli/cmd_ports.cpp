// `rig ports [--json]`: the serial ports libserialport sees, with USB identity (a bench tells
// boards apart by their adapter's serial number).
#include <memory>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "drivers/open_transport.hpp"
#include "drivers/serial_transport.hpp"
#include "rig/cli/command.hpp"
#include "rig/support/errors.hpp"

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_ports {
namespace {

struct Opts {
  bool json = false;
};

std::string usb_id(int id) { return id < 0 ? std::string("-") : fmt::format("{:04x}", id); }

int run(const Opts& o) {
  auto ports = drivers::list_serial_ports();
  if (!ports) throw std::runtime_error(ports.error().message);
  if (o.json) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& p : *ports) {
      nlohmann::json j{{"name", p.name}, {"transport", p.transport}, {"description", p.description}};
      if (p.usb_vendor_id >= 0) {
        j["usb_vendor_id"] = usb_id(p.usb_vendor_id);
        j["usb_product_id"] = usb_id(p.usb_product_id);
        j["usb_serial"] = p.usb_serial;
        j["usb_manufacturer"] = p.usb_manufacturer;
        j["usb_product"] = p.usb_product;
      }
      list.push_back(std::move(j));
    }
    fmt::print("{}\n", nlohmann::json{{"ports", list}}.dump(2));
    return rig::kExitOk;
  }
  if (ports->empty()) {
    fmt::print("no serial ports found (the other forms need no listing: {})\n", drivers::port_forms_list());
    return rig::kExitOk;
  }
  fmt::print("{:<20} {:<9} {:<9} {:<18} {:<20} {}\n", "PORT", "TYPE", "VID:PID", "SERIAL", "MANUFACTURER", "PRODUCT / DESCRIPTION");
  for (const auto& p : *ports) {
    const std::string vidpid = p.usb_vendor_id >= 0 ? usb_id(p.usb_vendor_id) + ":" + usb_id(p.usb_product_id) : "-";
    fmt::print("{:<20} {:<9} {:<9} {:<18} {:<20} {}\n", p.name, p.transport, vidpid,
               p.usb_serial.empty() ? "-" : p.usb_serial, p.usb_manufacturer.empty() ? "-" : p.usb_manufacturer,
               p.usb_product.empty() ? p.description : p.usb_product + " / " + p.description);
  }
  return rig::kExitOk;
}

const bool registered = rig::cli::register_command(
    {70, "ports", "List serial ports (USB vendor/product ids, serial number, manufacturer)", [](CLI::App& sub) -> rig::cli::Runner {
       auto o = std::make_shared<Opts>();
       sub.add_flag("--json", o->json, "print {\"ports\": [...]} as JSON");
       return [o] { return run(*o); };
     }});

}  // namespace
}  // namespace rig_cmd_ports
