# evtr_web: the operator server over the runtime (cpp-httplib), and its pure parts: snapshot JSON,
# request parsing, security checks, control arbitration. No plotting library (not evtr_eval).
file(GLOB EVTR_WEB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(evtr_web STATIC ${EVTR_WEB_SOURCES})
target_include_directories(evtr_web PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(evtr_web PUBLIC evtr_runtime PRIVATE PkgConfig::HTTPLIB fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json
  evtr_warnings evtr_tuning)

# The page's files: assets/web (the page) and uPlot's built files from npm (web/node_modules,
# installed by scripts/setup with `npm ci`), copied to <build>/share/evtr/web and installed to
# <prefix>/share/evtr/web. The binary finds either at ../share/evtr/web from its own folder's
# parent (build: <build>/app/evtr; installed: <prefix>/bin/evtr). Nothing is downloaded here.
set(EVTR_UPLOT_DIST ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/uplot/dist)
set(EVTR_UPLOT_FILES ${EVTR_UPLOT_DIST}/uPlot.iife.min.js ${EVTR_UPLOT_DIST}/uPlot.min.css)
foreach(f ${EVTR_UPLOT_FILES})
  if(NOT EXISTS ${f})
    message(FATAL_ERROR "${f} is missing: run scripts/setup (it runs `npm ci` in web/)")
  endif()
endforeach()
file(GLOB_RECURSE EVTR_PAGE_FILES CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/assets/web ${PROJECT_SOURCE_DIR}/assets/web/*)
set(EVTR_WEB_OUT ${PROJECT_BINARY_DIR}/share/evtr/web)
set(EVTR_WEB_COPIES)
foreach(f ${EVTR_UPLOT_FILES})
  get_filename_component(name ${f} NAME)
  add_custom_command(OUTPUT ${EVTR_WEB_OUT}/vendor/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${EVTR_WEB_OUT}/vendor/${name}
    DEPENDS ${f} COMMENT "web: vendor/${name} (uPlot, from npm)" VERBATIM)
  list(APPEND EVTR_WEB_COPIES ${EVTR_WEB_OUT}/vendor/${name})
endforeach()
foreach(rel ${EVTR_PAGE_FILES})
  add_custom_command(OUTPUT ${EVTR_WEB_OUT}/${rel}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${PROJECT_SOURCE_DIR}/assets/web/${rel} ${EVTR_WEB_OUT}/${rel}
    DEPENDS ${PROJECT_SOURCE_DIR}/assets/web/${rel} COMMENT "web: ${rel}" VERBATIM)
  list(APPEND EVTR_WEB_COPIES ${EVTR_WEB_OUT}/${rel})
endforeach()
add_custom_target(evtr_web_page ALL DEPENDS ${EVTR_WEB_COPIES})
set(EVTR_WEB_PAGE_DIR ${EVTR_WEB_OUT} PARENT_SCOPE)

include(GNUInstallDirs)
install(FILES ${EVTR_UPLOT_FILES} DESTINATION ${CMAKE_INSTALL_DATADIR}/evtr/web/vendor)
if(EXISTS ${PROJECT_SOURCE_DIR}/assets/web)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/assets/web/ DESTINATION ${CMAKE_INSTALL_DATADIR}/evtr/web)
endif()
