// What the TOML readers of rig/core (scenario.cpp, lab_config.cpp) say a node is in an error
// ("expected an integer, got a string") and the line they name. Needs toml++, which rig_core links privately: include it
// from rig/core's .cpp files only.
#pragma once

#include <cstddef>
#include <string>

#include <toml++/toml.h>

namespace rig::core {

inline std::string toml_type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    default: return "a date/time";
  }
}

inline std::size_t line_of(const toml::node& n) { return n.source().begin.line; }

}  // namespace rig::core
