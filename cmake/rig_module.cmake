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
