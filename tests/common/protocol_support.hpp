// Test support for the sans-I/O link protocol (drivers/link_protocol.hpp): what a writer thread
// does at one instant, without the thread.
#pragma once

#include <utility>
#include <vector>

#include "drivers/link_protocol.hpp"

namespace test_common {

// Every transmission `proto` wants at `now`, each reported written at once.
inline std::vector<drivers::Transmission> send_all(drivers::StreamProtocol& proto, drivers::LinkTime now) {
  std::vector<drivers::Transmission> sent;
  while (auto t = proto.next_transmission(now)) {
    proto.on_sent(*t, now);
    sent.push_back(std::move(*t));
  }
  return sent;
}

}  // namespace test_common
