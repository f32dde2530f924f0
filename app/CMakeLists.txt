# The evtr command-line application (one binary, subcommands).
file(GLOB EVTR_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_executable(evtr ${EVTR_APP_SOURCES})
target_include_directories(evtr PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(evtr PRIVATE evtr_core evtr_hw CLI11::CLI11 nlohmann_json::nlohmann_json
  opencv_core opencv_imgproc opencv_imgcodecs PkgConfig::FFTW3F evtr_warnings evtr_tuning)
