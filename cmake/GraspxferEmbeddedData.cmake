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

# The built-in robots' link meshes (data/robots/<robot>/collision/*.stl), embedded by the
# assembler's .incbin (no hex literal of a megabyte through CMake), looked up by their path
# relative to data/robots: detail::embedded_robot_file().
file(GLOB _gx_meshes RELATIVE ${PROJECT_SOURCE_DIR}/data/robots CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/data/robots/*/collision/*.stl)
list(SORT _gx_meshes)
set(_gx_asm "")
set(_gx_table "")
set(_gx_i 0)
foreach(_gx_rel IN LISTS _gx_meshes)
  set(_gx_sym "graspxfer_embedded_mesh_${_gx_i}")
  string(APPEND _gx_asm "    \".balign 16\\n\"\n    \".hidden ${_gx_sym}_begin\\n.globl ${_gx_sym}_begin\\n${_gx_sym}_begin:\\n\"\n"
    "    \".incbin \\\"${PROJECT_SOURCE_DIR}/data/robots/${_gx_rel}\\\"\\n\"\n"
    "    \".hidden ${_gx_sym}_end\\n.globl ${_gx_sym}_end\\n${_gx_sym}_end:\\n\"\n")
  string(APPEND _gx_table "extern \"C\" const char ${_gx_sym}_begin[];\nextern \"C\" const char ${_gx_sym}_end[];\n")
  string(APPEND _gx_entries "      {\"${_gx_rel}\", std::string_view(${_gx_sym}_begin, static_cast<std::size_t>(${_gx_sym}_end - ${_gx_sym}_begin))},\n")
  math(EXPR _gx_i "${_gx_i} + 1")
endforeach()
set(GRASPXFER_EMBEDDED_MESH_ASM "${_gx_asm}")
set(GRASPXFER_EMBEDDED_MESH_DECLS "${_gx_table}")
set(GRASPXFER_EMBEDDED_MESH_ENTRIES "${_gx_entries}")
configure_file(${PROJECT_SOURCE_DIR}/cmake/embedded_meshes.cpp.in
  ${PROJECT_BINARY_DIR}/generated/embedded_meshes.cpp @ONLY)
target_sources(graspxfer_robot PRIVATE ${PROJECT_BINARY_DIR}/generated/embedded_meshes.cpp)
list(TRANSFORM _gx_meshes PREPEND ${PROJECT_SOURCE_DIR}/data/robots/ OUTPUT_VARIABLE _gx_mesh_paths)
set_source_files_properties(${PROJECT_BINARY_DIR}/generated/embedded_meshes.cpp PROPERTIES OBJECT_DEPENDS "${_gx_mesh_paths}")
unset(_gx_asm)
unset(_gx_table)
unset(_gx_entries)
