# hostio: the host's own I/O, written once - pseudo-terminals, raw tty set-up, TCP listen, accept
# and connect. Used by the emulator (dsp-bridge/emulator, vc33-emu) and by the host driver
# (drivers/). Depends on nothing in this repository; no board code (the C89 board sources never
# see it). Docs: docs/link.md ("Host I/O").
add_library(hostio STATIC pty.cpp tcp.cpp)
add_library(rig::hostio ALIAS hostio)
# Headers are included as "hostio/xxx.hpp".
rig_module_headers(hostio hostio)
target_link_libraries(hostio PUBLIC Boost::headers Threads::Threads PRIVATE rig_warnings)
