# evtr_hw: devices behind core's interfaces (camera, base, simulator). Sources arrive with the
# simulator and hardware issues; the target exists so that app/ can already depend on it.
file(GLOB_RECURSE EVTR_HW_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# The EVK4 through OpenEB (docs/hardware.md, "OpenEB"): openeb_camera.cpp when CMake finds the
# Metavision SDK, no_openeb.cpp (the camera says "built without OpenEB") otherwise.
list(FILTER EVTR_HW_SOURCES EXCLUDE REGEX "/evk4/(openeb_camera|no_openeb)\\.cpp$")
set(EVTR_OPENEB_FOUND OFF)
if(NOT EVTR_WITH_OPENEB STREQUAL "OFF")
  if(EVTR_WITH_OPENEB STREQUAL "ON")
    find_package(MetavisionSDK COMPONENTS core stream REQUIRED)
  else()
    find_package(MetavisionSDK COMPONENTS core stream QUIET)
  endif()
  if(MetavisionSDK_FOUND)
    set(EVTR_OPENEB_FOUND ON)
  endif()
endif()
if(EVTR_OPENEB_FOUND)
  message(STATUS "evtr: the EVK4 through OpenEB ${MetavisionSDK_VERSION} (--source evk4)")
  list(APPEND EVTR_HW_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/evk4/openeb_camera.cpp)
else()
  message(STATUS "evtr: built without OpenEB: --source evk4 says so (EVTR_WITH_OPENEB=${EVTR_WITH_OPENEB}; docs/hardware.md)")
  list(APPEND EVTR_HW_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/evk4/no_openeb.cpp)
endif()
if(EVTR_HW_SOURCES)
  add_library(evtr_hw STATIC ${EVTR_HW_SOURCES})
  target_include_directories(evtr_hw PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(evtr_hw PUBLIC evtr_core
    PRIVATE yaml-cpp::yaml-cpp opencv_core opencv_imgproc opencv_imgcodecs evtr_warnings evtr_tuning)
  if(EVTR_OPENEB_FOUND)
    target_link_libraries(evtr_hw PRIVATE MetavisionSDK::base MetavisionSDK::core MetavisionSDK::stream)
  endif()
  # The simulator's per-pixel loops (log intensity, texture sampling) only vectorise at -O3
  # with g++ 12; they are most of the cost of a simulated second.
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/sim/event_camera.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/sim/renderer.cpp PROPERTIES COMPILE_OPTIONS "-O3")
else()
  add_library(evtr_hw INTERFACE)
  target_link_libraries(evtr_hw INTERFACE evtr_core)
endif()
add_library(evtr::hw ALIAS evtr_hw)
