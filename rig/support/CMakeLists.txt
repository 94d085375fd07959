# Small pieces every rig module shares: input errors with context, exit codes, SHA-256, checked
# numbers, UTF-8 text, input caps, and output files that cannot overwrite what they must not.
find_package(OpenSSL REQUIRED)
add_library(rig_support STATIC input_limits.cpp output_file.cpp text.cpp)
add_library(rig::support ALIAS rig_support)
rig_module_headers(rig_support rig/support)
target_link_libraries(rig_support PUBLIC fmt::fmt OpenSSL::Crypto PRIVATE rig_warnings)
