# rig_module_headers(<target> <module path>): put <target>'s own headers - and nothing else of the
# source tree - on its PUBLIC include path, under the names the code uses ("rig/db/run_view.hpp").
# A directory of the target's own in the build tree holds one link, <module path>, to the source
# folder; a target sees the headers of the modules it links and no others, so an include against
# the layers (scripts/check-layers.py, docs/architecture.md "Layers") does not compile.
function(rig_module_headers target module)
  set(root ${CMAKE_BINARY_DIR}/include/${target})
  get_filename_component(parent ${root}/${module} DIRECTORY)
  file(MAKE_DIRECTORY ${parent})
  if(NOT IS_SYMLINK ${root}/${module})
    file(CREATE_LINK ${CMAKE_SOURCE_DIR}/${module} ${root}/${module} SYMBOLIC)
  endif()
  target_include_directories(${target} PUBLIC ${root})
endfunction()

# rig_numeric_code(): the code in this folder (and below) is numerical - filters, C3x arithmetic,
# model fitting, and the tests that run them for millions of samples. The Sanitize build compiles
# everything else at -O0, where clang with ASan+UBSan is 2-4x faster to compile than at -O1, and
# the release build compiles the tests' own code at -O0 (tests/CMakeLists.txt). Numerical code
# keeps -O1 there, because at -O0 Eigen's expression templates run 10-15x slower and the tests
# would spend what the build saved (docs/performance.md "Build and CI"). Release libraries keep -O3.
if(CMAKE_BUILD_TYPE STREQUAL "Sanitize" OR CMAKE_BUILD_TYPE STREQUAL "Release")
  set(RIG_NUMERIC_TEST_FLAGS -O1)
endif()
macro(rig_numeric_code)
  set_property(DIRECTORY PROPERTY RIG_NUMERIC_CODE TRUE)
  if(CMAKE_BUILD_TYPE STREQUAL "Sanitize" OR (RIG_TEST_CODE AND CMAKE_BUILD_TYPE STREQUAL "Release"))
    add_compile_options(-O1)
  endif()
endmacro()
