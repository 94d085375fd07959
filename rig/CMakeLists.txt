# rig: harness, analysis, scoring, results database. Depends on drivers and dsp-bridge, never the reverse.
foreach(sub support analysis db core)
  add_subdirectory(${sub})
endforeach()
