# One GoogleTest executable per module folder (tests/<module>/*.cpp), discovered by ctest.
include(GoogleTest)

# ../shared/data beside the project root: tests that need it skip with a message when absent.
get_filename_component(EVTR_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)

add_library(evtr_test_support INTERFACE)
target_include_directories(evtr_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(evtr_test_support INTERFACE
  EVTR_SHARED_DATA_DIR="${EVTR_SHARED_DATA_DIR}"
  EVTR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  EVTR_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_link_libraries(evtr_test_support INTERFACE GTest::gtest GTest::gtest_main GTest::gmock)

# Per-test timeout in seconds; the sanitizer presets raise it (a test's fixture teaches a map,
# several times slower under TSan).
set(EVTR_TEST_TIMEOUT 600 CACHE STRING "Timeout of each test, seconds")
file(GLOB EVTR_TEST_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${EVTR_TEST_DIRS})
  get_filename_component(module ${dir} NAME)
  if(module STREQUAL "ui" AND NOT TARGET evtr_ui)
    message(STATUS "tests/ui left out: the GUI is not built")
  elseif(IS_DIRECTORY ${dir} AND NOT dir MATCHES "/support$")
    file(GLOB sources CONFIGURE_DEPENDS ${dir}/*.cpp)
    if(sources)
      set(target evtr_tests_${module})
      add_executable(${target} ${sources})
      target_link_libraries(${target} PRIVATE evtr_core evtr_test_support evtr_warnings evtr_tuning
        PkgConfig::FFTW3F opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json)
      if(TARGET evtr_hw)
        target_link_libraries(${target} PRIVATE evtr_hw)
      endif()
      if(TARGET evtr_runtime)
        target_link_libraries(${target} PRIVATE evtr_runtime)
      endif()
      if(TARGET evtr_web AND module STREQUAL "web")
        target_link_libraries(${target} PRIVATE evtr_web PkgConfig::HTTPLIB)
        target_compile_definitions(${target} PRIVATE EVTR_WEB_PAGE_DIR="${EVTR_WEB_PAGE_DIR}")
        add_dependencies(${target} evtr_web_page)
      endif()
      if(TARGET evtr_eval AND module STREQUAL "app")
        target_link_libraries(${target} PRIVATE evtr_eval)
      endif()
      if(module STREQUAL "ui")
        target_link_libraries(${target} PRIVATE evtr_ui)
      endif()
      if(module STREQUAL "cli" AND TARGET evtr_ui)
        target_compile_definitions(${target} PRIVATE EVTR_TEST_GUI=1)  # evtr demo opens the window
      endif()
      if((module STREQUAL "cli" OR module STREQUAL "map" OR module STREQUAL "web" OR module STREQUAL "ui") AND TARGET evtr)
        add_dependencies(${target} evtr)
        target_compile_definitions(${target} PRIVATE EVTR_CLI="$<TARGET_FILE:evtr>" EVTR_CMAKE="${CMAKE_COMMAND}")
      endif()
      gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${EVTR_TEST_TIMEOUT})
    endif()
  endif()
endforeach()

# The operator page in a real browser (web/tests/browser_test.mjs: Debian's chromium driven by
# playwright-core from web/node_modules) against `evtr serve --sim smoke`; it skips (77) with the
# reason when chromium or playwright-core is missing. Its screenshot goes to <build>/screenshots.
find_program(EVTR_NODE node)
if(EVTR_NODE AND TARGET evtr)
  add_test(NAME WebPage.OperatorSessionInChromium
    COMMAND ${EVTR_NODE} ${PROJECT_SOURCE_DIR}/web/tests/browser_test.mjs $<TARGET_FILE:evtr> ${PROJECT_BINARY_DIR}/screenshots)
  set_tests_properties(WebPage.OperatorSessionInChromium PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
else()
  message(STATUS "  browser test: off (no node)")
endif()
