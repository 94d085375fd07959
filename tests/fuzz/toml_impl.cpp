// toml++'s implementation compiled once, instrumented with the fuzzers (Debian's libtomlplusplus
// is not), so the fuzzers see the TOML parser's branches too. Its two known upstream faults and
// how the fuzz build steps around them: tests/fuzz/CMakeLists.txt.
#define TOML_IMPLEMENTATION
#include <toml++/toml.h>
