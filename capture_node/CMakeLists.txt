# The capture node: Wii Remotes (or a simulation, or a replay) in, calibrated
# sensor samples out to the server.
add_library(posewatch_capture
  hid/scripted_transport.cc
  wiimote/wiimote_driver.cc
  wiimote/wiimote_protocol.cc
)
target_link_libraries(posewatch_capture PUBLIC posewatch_common)
