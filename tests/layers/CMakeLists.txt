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
