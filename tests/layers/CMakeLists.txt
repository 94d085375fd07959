# The layer rule (scripts/check-layers.py, docs/architecture.md "Layers"): the tree's includes in
# the allowed direction with no cycle; the table in docs/architecture.md the one the script uses;
# and the script rejecting forbidden includes in small trees of its own. Debian's python3 only.
find_program(RIG_DEBIAN_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT RIG_DEBIAN_PYTHON3)
  find_program(RIG_DEBIAN_PYTHON3 NAMES python3 REQUIRED)
endif()
add_test(NAME layers.include_direction
  COMMAND ${RIG_DEBIAN_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/check-layers.py ${CMAKE_SOURCE_DIR})
add_test(NAME layers.architecture_doc
  COMMAND ${RIG_DEBIAN_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/check-layers.py --check-doc
          ${CMAKE_SOURCE_DIR}/docs/architecture.md)
add_test(NAME layers.rejects_forbidden
  COMMAND ${RIG_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_check_layers.py -v)

# Each unity-built target's sources can share one translation unit (scripts/check-unity.py; the
# list is RIG_UNITY_TARGETS in the top-level CMakeLists.txt), and the checker rejects the two
# hazards in small files of its own. Needs Universal Ctags (scripts/setup.sh installs it).
foreach(t ${RIG_UNITY_TARGETS})
  get_target_property(srcs ${t} SOURCES)
  get_target_property(dir ${t} SOURCE_DIR)
  set(files)
  foreach(s ${srcs})
    get_source_file_property(skip ${s} TARGET_DIRECTORY ${t} SKIP_UNITY_BUILD_INCLUSION)
    if(skip)
      continue()  # compiled on its own
    endif()
    cmake_path(ABSOLUTE_PATH s BASE_DIRECTORY ${dir} OUTPUT_VARIABLE abs)
    list(APPEND files ${abs})
  endforeach()
  add_test(NAME layers.unity_${t} COMMAND ${RIG_DEBIAN_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/check-unity.py ${t} ${files})
endforeach()
add_test(NAME layers.unity_rejects_collisions
  COMMAND ${RIG_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_check_unity.py -v)
