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

# The desktop GUI (ui/): Dear ImGui 1.86 (libimgui-dev, with its glfw and opengl3 backends as
# source), stb (libstb-dev), GLFW (libglfw3-dev) and OpenGL (libgl-dev). When any is missing the
# GUI is left out, and the configure summary says which.
set(EVTR_GUI_ENABLED OFF)
if(EVTR_FUZZ OR NOT EVTR_BUILD_APP)
  set(EVTR_GUI_SUMMARY "OFF (not built in this configuration)")
elseif(NOT EVTR_GUI)
  set(EVTR_GUI_SUMMARY "OFF (EVTR_GUI=OFF)")
else()
  set(evtr_gui_missing "")
  pkg_check_modules(IMGUI QUIET IMPORTED_TARGET imgui)
  pkg_check_modules(STB QUIET IMPORTED_TARGET stb)
  pkg_check_modules(GLFW3 QUIET IMPORTED_TARGET glfw3)
  set(OpenGL_GL_PREFERENCE GLVND)
  find_package(OpenGL QUIET)
  if(NOT IMGUI_FOUND OR NOT EXISTS /usr/share/doc/libimgui-dev/examples/backends/imgui_impl_glfw.cpp)
    list(APPEND evtr_gui_missing libimgui-dev)
  endif()
  if(NOT STB_FOUND)
    list(APPEND evtr_gui_missing libstb-dev)
  endif()
  if(NOT GLFW3_FOUND)
    list(APPEND evtr_gui_missing libglfw3-dev)
  endif()
  if(NOT OpenGL_FOUND)
    list(APPEND evtr_gui_missing libgl-dev)
  endif()
  if(evtr_gui_missing)
    list(JOIN evtr_gui_missing " " evtr_gui_missing_text)
    set(EVTR_GUI_SUMMARY "OFF (missing ${evtr_gui_missing_text}: run scripts/setup)")
    message(STATUS "GUI left out: missing ${evtr_gui_missing_text} (scripts/setup installs them)")
  else()
    set(EVTR_GUI_ENABLED ON)
    set(EVTR_GUI_SUMMARY "ON (Dear ImGui ${IMGUI_VERSION}, GLFW ${GLFW3_VERSION})")
  endif()
endif()
