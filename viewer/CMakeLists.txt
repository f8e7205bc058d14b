# The viewer: the server's poses for one session, rendered with GLFW +
# OpenGL 3.3 core (libepoxy loads the GL functions), text from stb_easy_font,
# screenshots through stb_image_write.
pkg_check_modules(EPOXY REQUIRED IMPORTED_TARGET epoxy)
find_path(STB_INCLUDE_DIR stb/stb_easy_font.h REQUIRED)
find_library(STB_LIBRARY stb REQUIRED)

add_library(posewatch_viewer_link link/viewer_link.cc)
target_link_libraries(posewatch_viewer_link PUBLIC posewatch_net)

add_library(posewatch_render
  render/gl_program.cc
  render/mesh.cc
  render/offscreen_target.cc
  render/orbit_camera.cc
  render/scene_renderer.cc
  render/text_overlay.cc
)
target_include_directories(posewatch_render SYSTEM PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(posewatch_render PUBLIC posewatch_common PkgConfig::EPOXY PRIVATE ${STB_LIBRARY})

# What the window shows: frames from a source (live, the server's replay, a
# local BVH), one replay control, the text beside the body, the alert
# banner, the activity strip and where each goes on the window. No GL in here.
add_library(posewatch_view view/activity_strip.cc view/alert_banner.cc view/body_shape.cc
  view/frame_source.cc view/overlay_lines.cc view/replay_control.cc view/screen_layout.cc)
target_link_libraries(posewatch_view PUBLIC posewatch_viewer_link PRIVATE spdlog::spdlog)

add_executable(posewatch-viewer tools/posewatch_viewer.cc)
target_link_libraries(posewatch-viewer PRIVATE posewatch_view posewatch_render posewatch_vmc glfw
  CLI11::CLI11 spdlog::spdlog)
