# evtr_runtime: session wiring, config, the repeat pipeline and its drivers (used by the CLI, the GUI and
# the web server). No plotting library: that is evtr_eval below.
file(GLOB_RECURSE EVTR_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/runtime/src/*.cpp)
add_library(evtr_runtime STATIC ${EVTR_RUNTIME_SOURCES})
target_include_directories(evtr_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/runtime/include)
target_link_libraries(evtr_runtime PUBLIC evtr_core evtr_hw PRIVATE yaml-cpp::yaml-cpp fmt::fmt nlohmann_json::nlohmann_json
  opencv_core opencv_imgcodecs evtr_warnings evtr_tuning)

# evtr_eval: the evaluation suites, plots and reports (PLplot), so that the runtime the GUI and
# the web server link has no plotting dependency.
file(GLOB_RECURSE EVTR_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/eval/src/*.cpp)
add_library(evtr_eval STATIC ${EVTR_EVAL_SOURCES})
target_include_directories(evtr_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/eval/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/runtime/src)
target_link_libraries(evtr_eval PUBLIC evtr_runtime PRIVATE fmt::fmt PkgConfig::PLPLOT nlohmann_json::nlohmann_json
  evtr_warnings evtr_tuning)

# The evtr command-line application (one binary, subcommands).
file(GLOB EVTR_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_executable(evtr ${EVTR_APP_SOURCES})
target_include_directories(evtr PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(evtr PRIVATE evtr_web evtr_eval evtr_runtime evtr_core evtr_hw CLI11::CLI11 nlohmann_json::nlohmann_json
  opencv_core opencv_imgproc opencv_imgcodecs PkgConfig::FFTW3F evtr_warnings evtr_tuning)

# `cmake --install BUILD --prefix P`: P/bin/evtr, with the shipped worlds and default configuration
# in P/share/evtr, where the installed binary finds them (app/src/cmd_sim.cpp: worlds_dir).
include(GNUInstallDirs)
file(RELATIVE_PATH EVTR_INSTALLED_WORLDS ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_DATADIR}/evtr/worlds)
target_compile_definitions(evtr PRIVATE EVTR_INSTALLED_WORLDS="${EVTR_INSTALLED_WORLDS}")
# `evtr gui` when the GUI is built (EVTR_GUI and its packages; the configure summary says).
if(TARGET evtr_ui)
  target_link_libraries(evtr PRIVATE evtr_ui)
  target_compile_definitions(evtr PRIVATE EVTR_HAVE_GUI=1)
endif()
install(TARGETS evtr RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/assets/worlds/ DESTINATION ${CMAKE_INSTALL_DATADIR}/evtr/worlds FILES_MATCHING PATTERN "*.yaml")
install(FILES ${PROJECT_SOURCE_DIR}/assets/config/default.yaml DESTINATION ${CMAKE_INSTALL_DATADIR}/evtr/config)
