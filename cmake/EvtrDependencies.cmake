# Every third-party dependency comes from a Debian package (scripts/setup installs them).
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3F REQUIRED IMPORTED_TARGET fftw3f)
# Plots (run/suite reports) are drawn with PLplot's C API; the cairo driver writes the PNGs.
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)

# core reads map.yaml, so the fuzz configuration (core only) needs yaml-cpp too.
find_package(yaml-cpp REQUIRED)
# Debian's yaml-cpp 0.7 exports a plain `yaml-cpp` target; newer releases export the namespaced one.
if(TARGET yaml-cpp AND NOT TARGET yaml-cpp::yaml-cpp)
  add_library(yaml-cpp::yaml-cpp ALIAS yaml-cpp)
endif()

# The web requests' fuzzer (fuzz configuration) parses JSON too.
find_package(nlohmann_json 3 REQUIRED)

if(NOT EVTR_FUZZ)
  find_package(CLI11 REQUIRED)
  # The operator server (web/): Debian's cpp-httplib 0.11, a compiled library with pkg-config.
  pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  find_package(Threads REQUIRED)
  if(EVTR_BUILD_TESTS)
    find_package(GTest REQUIRED)
    find_package(benchmark REQUIRED)
  endif()
endif()
