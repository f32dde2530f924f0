# evtr_hw: devices behind core's interfaces (camera, base, simulator). Sources arrive with the
# simulator and hardware issues; the target exists so that app/ can already depend on it.
file(GLOB_RECURSE EVTR_HW_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(EVTR_HW_SOURCES)
  add_library(evtr_hw STATIC ${EVTR_HW_SOURCES})
  target_include_directories(evtr_hw PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(evtr_hw PUBLIC evtr_core
    PRIVATE yaml-cpp::yaml-cpp opencv_core opencv_imgproc opencv_imgcodecs evtr_warnings evtr_tuning)
  # The simulator's per-pixel loops (log intensity, texture sampling) only vectorise at -O3
  # with g++ 12; they are most of the cost of a simulated second.
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/sim/event_camera.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/sim/renderer.cpp PROPERTIES COMPILE_OPTIONS "-O3")
else()
  add_library(evtr_hw INTERFACE)
  target_link_libraries(evtr_hw INTERFACE evtr_core)
endif()
add_library(evtr::hw ALIAS evtr_hw)
