# evtr_ui: the Dear ImGui + GLFW desktop front-end over the long-lived runtime (docs/gui.md). It
# links evtr_runtime only (never evtr_eval or PLplot). The top-level CMakeLists decides whether it
# is built (EVTR_GUI) and has already found imgui, stb, glfw3 and OpenGL.

# Debian's libimgui-dev ships the platform and renderer backends as source, not in libimgui.a:
# compiled here from where the package puts them, without our warning set (not our code).
set(EVTR_IMGUI_BACKENDS /usr/share/doc/libimgui-dev/examples/backends)
add_library(evtr_imgui_backends STATIC
  ${EVTR_IMGUI_BACKENDS}/imgui_impl_glfw.cpp
  ${EVTR_IMGUI_BACKENDS}/imgui_impl_opengl3.cpp)
target_link_libraries(evtr_imgui_backends PUBLIC PkgConfig::IMGUI PkgConfig::GLFW3 OpenGL::GL ${CMAKE_DL_LIBS})
target_include_directories(evtr_imgui_backends PUBLIC /usr/include/imgui/backends)
target_compile_options(evtr_imgui_backends PRIVATE -w)
# Debian's imgui_impl_opengl3_loader.h (1.86) indexes one past its 53-entry array of GL procedures
# while loading them (UBSan: "index 53 out of bounds"), in the asan preset's GUI runs. It is the
# library's code, not ours: built without UBSan's bounds check.
if(CMAKE_CXX_FLAGS MATCHES "sanitize=[^ ]*undefined")
  set_source_files_properties(${EVTR_IMGUI_BACKENDS}/imgui_impl_opengl3.cpp PROPERTIES COMPILE_OPTIONS "-fno-sanitize=bounds")
endif()

file(GLOB EVTR_UI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(evtr_ui STATIC ${EVTR_UI_SOURCES})
target_include_directories(evtr_ui PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(evtr_ui PUBLIC evtr_runtime PkgConfig::IMGUI PkgConfig::GLFW3
  PRIVATE evtr_imgui_backends PkgConfig::STB OpenGL::GL fmt::fmt Threads::Threads evtr_warnings evtr_tuning)
