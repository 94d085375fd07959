# rig_analysis: the paper's sections 2-4 (checks, detrending, AR/ARMA fitting), synthesis, Allan
# deviation, record I/O. Pure kernels over spans, plus the file readers/writers at its edge.
rig_numeric_code()  # cmake/rig_module.cmake: -O1 in the Sanitize build
file(GLOB RIG_ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # SHA-256 of records (record_io)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)  # autocovariances (libfftw3-dev)
add_library(rig_analysis STATIC ${RIG_ANALYSIS_SOURCES})
add_library(rig::analysis ALIAS rig_analysis)
rig_module_headers(rig_analysis rig/analysis)
target_link_libraries(rig_analysis
  PUBLIC rig::support Eigen3::Eigen Boost::headers
  PRIVATE rig_warnings fmt::fmt tomlplusplus::tomlplusplus OpenSSL::Crypto PkgConfig::FFTW3)
