# Embeds the shipped robot URDFs in the robot layer (graspxfer_robot), so C++ users load the
# built-in robots without any data files. The .urdf files under data/robots stay the one source of
# truth (also installed into share/graspxfer/robots and shipped in the wheel as graspxfer/data/robots):
# editing one re-runs CMake, which regenerates the source. Bytes are written as hex so no file
# content can break the C++ literal.
set(_gx_fanuc_urdf ${PROJECT_SOURCE_DIR}/data/robots/fanuc_lrmate200id7l.urdf)
file(READ ${_gx_fanuc_urdf} _gx_hex HEX)
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," GRASPXFER_FANUC_LRMATE200ID7L_URDF_BYTES "${_gx_hex}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_gx_fanuc_urdf})
configure_file(${PROJECT_SOURCE_DIR}/cmake/embedded_robots.cpp.in
  ${PROJECT_BINARY_DIR}/generated/embedded_robots.cpp @ONLY)
target_sources(graspxfer_robot PRIVATE ${PROJECT_BINARY_DIR}/generated/embedded_robots.cpp)
unset(_gx_hex)
