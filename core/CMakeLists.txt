# evtr_core: the algorithms. No threads, no devices, no UI, no network.
file(GLOB_RECURSE EVTR_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(evtr_core STATIC ${EVTR_CORE_SOURCES})
add_library(evtr::core ALIAS evtr_core)
target_include_directories(evtr_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(evtr_core
  PUBLIC Eigen3::Eigen spdlog::spdlog fmt::fmt
  PRIVATE PkgConfig::FFTW3F yaml-cpp::yaml-cpp opencv_core opencv_imgproc opencv_imgcodecs evtr_warnings evtr_tuning)
set_target_properties(evtr_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
