# rig_drivers: the host side of the board link - transports (serial, tty/pty, TCP, loopback,
# spawned emulator, fault injector), the link protocol and session, the port listing and the
# logging facade (drivers/log.hpp, public: rig uses it too). Host I/O (pty, raw tty, TCP) through
# hostio/, shared with the emulator. Knows nothing of rig/.
file(GLOB RIG_DRIVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/detail/*.cpp)
add_library(rig_drivers STATIC ${RIG_DRIVERS_SOURCES})
add_library(rig::drivers ALIAS rig_drivers)
# Headers are included as "drivers/xxx.hpp".
rig_module_headers(rig_drivers drivers)
target_link_libraries(rig_drivers
  PUBLIC dsp_wire Boost::headers Threads::Threads nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog
  PRIVATE hostio rig_warnings PkgConfig::LIBSERIALPORT)
