# libFuzzer targets for the decoders and the web requests (configure with clang: the `fuzz` preset).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "EVTR_FUZZ needs clang (use the fuzz preset: clang++-19)")
endif()
file(GLOB EVTR_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${EVTR_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE evtr_core)
endforeach()

# The web requests' parser: the fuzz configuration builds core only, so the parser's sources and
# the runtime's command helpers (check_map_name) are built into the target itself.
target_sources(fuzz_request PRIVATE ${PROJECT_SOURCE_DIR}/web/src/command_request.cpp
  ${PROJECT_SOURCE_DIR}/app/runtime/src/runtime_commands.cpp)
target_include_directories(fuzz_request PRIVATE ${PROJECT_SOURCE_DIR}/web/include ${PROJECT_SOURCE_DIR}/app/runtime/include)
target_link_libraries(fuzz_request PRIVATE fmt::fmt nlohmann_json::nlohmann_json)
