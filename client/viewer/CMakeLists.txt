# deform-view (client/viewer/README.md): built only where GLFW, OpenGL with EGL, Dear ImGui and
# libpng are found, so that core and server builds elsewhere need none of them.
find_package(glfw3 3.3 CONFIG QUIET)
find_package(OpenGL QUIET COMPONENTS OpenGL EGL)
find_package(PNG QUIET)
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(IMGUI QUIET IMPORTED_TARGET imgui)
endif()
# Debian ships Dear ImGui's GLFW and OpenGL 3 backends as sources in its docs folder.
find_path(DEFORM_IMGUI_BACKENDS imgui_impl_opengl3.cpp
          PATHS /usr/share/doc/libimgui-dev/examples/backends NO_DEFAULT_PATH)
find_path(DEFORM_IMGUI_BACKEND_HEADERS imgui_impl_opengl3.h PATH_SUFFIXES imgui/backends)
if(NOT (glfw3_FOUND AND OpenGL_OpenGL_FOUND AND OpenGL_EGL_FOUND AND PNG_FOUND AND IMGUI_FOUND
        AND DEFORM_IMGUI_BACKENDS AND DEFORM_IMGUI_BACKEND_HEADERS))
  message(STATUS "deform-view: not built (needs libglfw3-dev, libimgui-dev, libegl-dev, libpng-dev)")
  return()
endif()

# No GL: the image files, camera, editor model and script parser (unit-tested without a display).
add_library(deform_viewer_model STATIC image.cpp camera.cpp editor_model.cpp script.cpp)
target_include_directories(deform_viewer_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(deform_viewer_model PUBLIC deform_core deform_client PRIVATE PNG::PNG deform_warnings)

# GL: the renderer, the headless context, the viewer's actions and the script runner.
add_library(deform_viewer STATIC renderer.cpp headless_context.cpp remote_session.cpp viewer.cpp
                                 script_runner.cpp)
target_link_libraries(deform_viewer PUBLIC deform_viewer_model deform_client
                      PRIVATE OpenGL::OpenGL OpenGL::EGL nlohmann_json::nlohmann_json deform_warnings)

# Third-party sources: compiled without the project's warning flags.
add_library(deform_imgui_backends STATIC ${DEFORM_IMGUI_BACKENDS}/imgui_impl_glfw.cpp
                                         ${DEFORM_IMGUI_BACKENDS}/imgui_impl_opengl3.cpp)
target_include_directories(deform_imgui_backends PUBLIC ${DEFORM_IMGUI_BACKEND_HEADERS})
target_link_libraries(deform_imgui_backends PUBLIC PkgConfig::IMGUI glfw ${CMAKE_DL_LIBS})
target_compile_options(deform_imgui_backends PRIVATE -w)
# Debian's imgui 1.86 OpenGL loader fills its function table past the union's declared length
# (imgui_impl_opengl3_loader.h load_procs): harmless in practice, but UBSan's bounds check stops
# on it. Third-party code: that one check is off for these two files in sanitizer builds.
if(DEFORM_SANITIZE MATCHES "undefined")
  target_compile_options(deform_imgui_backends PRIVATE -fno-sanitize=bounds)
endif()

add_executable(deform-view main.cpp)
target_link_libraries(deform-view PRIVATE deform_viewer deform_imgui_backends OpenGL::OpenGL
                      CLI11::CLI11 deform_warnings)
