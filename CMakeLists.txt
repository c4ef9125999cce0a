cmake_minimum_required(VERSION 3.18)
# The one version number of graspxfer; pyproject.toml reads it from here.
project(graspxfer VERSION 0.2.0 LANGUAGES C CXX)

option(GRASPXFER_BUILD_TESTS "Build the GoogleTest suite" ON)
option(GRASPXFER_BUILD_PYTHON "Build the Python extension module graspxfer._core" ON)
option(GRASPXFER_INPLACE_EXTENSION "Put _core next to python/graspxfer (PYTHONPATH=python for development)" ON)
option(BUILD_SHARED_LIBS "Build the graspxfer libraries (one per layer) as shared libraries" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
include(cmake/GraspxferDependencies.cmake)

# One place that sets the warnings for every target of ours.
function(graspxfer_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
endfunction()

# ---------------------------------------------------------------- library
# One target per layer (docs/design.md, "Layers"); each links only the layers below it and the
# third-party libraries its own files include. graspxfer (planner + config) is the umbrella users
# link. The direction of the #include lines is checked by the layering test (tests/check_layering.cmake).
set(GX_SRC ${PROJECT_SOURCE_DIR}/cpp/src)
set(GX_PCL_INCLUDES ${PCL_INCLUDE_DIRS})

# PCL's headers (as system headers: their warnings are not ours) and definitions, for a layer whose
# files include them; the PCL libraries it links are listed with the layer.
function(graspxfer_use_pcl target)
  target_include_directories(${target} SYSTEM PRIVATE ${GX_PCL_INCLUDES})
  target_compile_definitions(${target} PRIVATE ${PCL_DEFINITIONS})
endfunction()

# Settings every layer shares: C++ include roots, warnings, Eigen kept single-threaded.
function(graspxfer_layer target export_name)
  add_library(graspxfer::${export_name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name}
    VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
  target_include_directories(${target} PRIVATE ${GX_SRC})
  # Eigen would otherwise run its own OpenMP regions inside our single-threaded sections.
  target_compile_definitions(${target} PRIVATE EIGEN_DONT_PARALLELIZE)
  graspxfer_set_warnings(${target})
endfunction()

# core: point clouds, grasps, warps, file I/O (PCD/PLY through PCL, depth images, config files), visibility.
add_library(graspxfer_core
  ${GX_SRC}/core/types.cpp
  ${GX_SRC}/core/warp.cpp
  ${GX_SRC}/core/io/files.cpp
  ${GX_SRC}/core/io/pcd.cpp
  ${GX_SRC}/core/io/ply.cpp
  ${GX_SRC}/core/io/pcl_blob.cpp
  ${GX_SRC}/core/io/obj.cpp
  ${GX_SRC}/core/io/stl.cpp
  ${GX_SRC}/core/io/mesh.cpp
  ${GX_SRC}/core/io/io.cpp
  ${GX_SRC}/core/io/depth.cpp
  ${GX_SRC}/core/config_tree.cpp
  ${GX_SRC}/core/mesh_sampling.cpp
  ${GX_SRC}/core/visibility.cpp)
graspxfer_layer(graspxfer_core core)
target_include_directories(graspxfer_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/cpp/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
graspxfer_use_pcl(graspxfer_core)
target_link_libraries(graspxfer_core PUBLIC Eigen3::Eigen
  PRIVATE pcl_common pcl_io yaml-cpp $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)

# registration: coherent point drift (EM driver, E-step, per-CPU kernels).
add_library(graspxfer_registration
  ${GX_SRC}/registration/registration.cpp
  ${GX_SRC}/registration/cpd_kernels_generic.cpp
  ${GX_SRC}/registration/cpd_kernels_avx2.cpp
  ${GX_SRC}/registration/cpd_kernels_avx512.cpp)
graspxfer_layer(graspxfer_registration registration)
target_link_libraries(graspxfer_registration PUBLIC graspxfer_core PRIVATE OpenMP::OpenMP_CXX)
# The CPD kernels are written to vectorise; let the compiler fuse multiply-adds there, and treat
# floating-point compares as non-trapping so that the clamps in their loops can be vectorised.
set_source_files_properties(${GX_SRC}/registration/cpd_kernels_generic.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=fast;-fno-trapping-math")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(${GX_SRC}/registration/cpd_kernels_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-ffp-contract=fast;-fno-trapping-math")
  set_source_files_properties(${GX_SRC}/registration/cpd_kernels_avx512.cpp PROPERTIES
    COMPILE_OPTIONS "-mavx512f;-mfma;-mprefer-vector-width=512;-ffp-contract=fast;-fno-trapping-math;-Wno-maybe-uninitialized")
endif()

# perception: scene segmentation (PCL filters, RANSAC, normals, clustering).
add_library(graspxfer_perception
  ${GX_SRC}/perception/internal.cpp
  ${GX_SRC}/perception/steps.cpp
  ${GX_SRC}/perception/lccp.cpp
  ${GX_SRC}/perception/occlusion.cpp
  ${GX_SRC}/perception/segment.cpp)
graspxfer_layer(graspxfer_perception perception)
graspxfer_use_pcl(graspxfer_perception)
target_link_libraries(graspxfer_perception PUBLIC graspxfer_core
  PRIVATE pcl_common pcl_kdtree pcl_search pcl_filters pcl_segmentation pcl_features pcl_sample_consensus pcl_octree)

# recognition: template database, canonical forms, shape signatures, recognition.
add_library(graspxfer_recognition
  ${GX_SRC}/recognition/template.cpp
  ${GX_SRC}/recognition/manifest.cpp
  ${GX_SRC}/recognition/store.cpp
  ${GX_SRC}/recognition/canonical_form.cpp
  ${GX_SRC}/recognition/shape_signature.cpp
  ${GX_SRC}/recognition/alignment.cpp
  ${GX_SRC}/recognition/shortlist.cpp
  ${GX_SRC}/recognition/recognizer.cpp)
graspxfer_layer(graspxfer_recognition recognition)
graspxfer_use_pcl(graspxfer_recognition)
target_link_libraries(graspxfer_recognition PUBLIC graspxfer_core graspxfer_registration
  PRIVATE OpenMP::OpenMP_CXX pcl_common pcl_kdtree pcl_search pcl_features $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)

# grasping: grasp transfer, completion, quality, collision (FCL), orientation and pose refinement.
add_library(graspxfer_grasping
  ${GX_SRC}/grasping/transfer.cpp
  ${GX_SRC}/grasping/completion.cpp
  ${GX_SRC}/grasping/quality.cpp
  ${GX_SRC}/grasping/collision.cpp
  ${GX_SRC}/grasping/orientation_search.cpp
  ${GX_SRC}/grasping/pose_refinement.cpp
  ${GX_SRC}/grasping/sampling.cpp)
graspxfer_layer(graspxfer_grasping grasping)
graspxfer_use_pcl(graspxfer_grasping)
target_link_libraries(graspxfer_grasping PUBLIC graspxfer_core graspxfer_recognition
  PRIVATE OpenMP::OpenMP_CXX pcl_common pcl_kdtree fcl)

# robot: URDF kinematic chain (KDL, urdfdom), analytic and numeric IK, the embedded robots.
add_library(graspxfer_robot
  ${GX_SRC}/robot/urdf_chain.cpp
  ${GX_SRC}/robot/ik_analytic.cpp
  ${GX_SRC}/robot/ik_numeric.cpp
  ${GX_SRC}/robot/link_geometry.cpp
  ${GX_SRC}/robot/kinematics.cpp)
graspxfer_layer(graspxfer_robot robot)
target_include_directories(graspxfer_robot SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(graspxfer_robot PUBLIC graspxfer_core PRIVATE ${orocos_kdl_LIBRARIES} urdfdom::urdfdom_model)

# graspxfer: the planner and its configuration files, on top of every layer.
add_library(graspxfer
  ${GX_SRC}/planner/planner.cpp
  ${GX_SRC}/planner/arm.cpp
  ${GX_SRC}/planner/stages.cpp
  ${GX_SRC}/planner/local_cut.cpp
  ${GX_SRC}/planner/scene.cpp
  ${GX_SRC}/planner/plan_json.cpp
  ${GX_SRC}/planner/planner_config.cpp)
set_target_properties(graspxfer PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
add_library(graspxfer::graspxfer ALIAS graspxfer)
target_include_directories(graspxfer PRIVATE ${GX_SRC})
target_compile_definitions(graspxfer PRIVATE EIGEN_DONT_PARALLELIZE)
graspxfer_set_warnings(graspxfer)
target_link_libraries(graspxfer
  PUBLIC graspxfer_core graspxfer_registration graspxfer_perception graspxfer_recognition graspxfer_grasping graspxfer_robot
  PRIVATE OpenMP::OpenMP_CXX yaml-cpp fcl $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
set(GRASPXFER_TARGETS graspxfer_core graspxfer_registration graspxfer_perception graspxfer_recognition
  graspxfer_grasping graspxfer_robot graspxfer)

configure_file(cmake/version.hpp.in ${PROJECT_BINARY_DIR}/include/graspxfer/version.hpp @ONLY)
# The shipped robot URDFs, compiled into the robot layer (Robot::fanuc_lr_mate_200id_7l()).
include(cmake/GraspxferEmbeddedData.cmake)

# ---------------------------------------------------------------- install + export
if(NOT SKBUILD)
  install(TARGETS ${GRASPXFER_TARGETS} EXPORT graspxferTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY cpp/include/graspxfer ${PROJECT_BINARY_DIR}/include/graspxfer
    DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY data/robots DESTINATION ${CMAKE_INSTALL_DATADIR}/graspxfer)
  install(EXPORT graspxferTargets NAMESPACE graspxfer::
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/graspxfer)
  configure_package_config_file(cmake/graspxferConfig.cmake.in
    ${PROJECT_BINARY_DIR}/graspxferConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/graspxfer)
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/graspxferConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/graspxferConfig.cmake ${PROJECT_BINARY_DIR}/graspxferConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/graspxfer)
else()
  # The wheel ships the robot data where graspxfer.kinematics.ROBOTS_DIR looks for it.
  install(DIRECTORY data/robots DESTINATION graspxfer/data COMPONENT python)
endif()

# ---------------------------------------------------------------- python
if(GRASPXFER_BUILD_PYTHON)
  find_package(Python 3.8 REQUIRED COMPONENTS Interpreter Development.Module)
  if(NOT pybind11_DIR)
    execute_process(COMMAND ${Python_EXECUTABLE} -m pybind11 --cmakedir
      OUTPUT_VARIABLE pybind11_DIR OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  endif()
  find_package(pybind11 2.10 CONFIG REQUIRED)
  # The bindings are one file per module (bind_<module>.cpp) plus module.cpp; listed by a glob so
  # that a new binding file needs no CMake edit.
  file(GLOB GRASPXFER_BINDINGS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bindings/*.cpp)
  pybind11_add_module(_core ${GRASPXFER_BINDINGS})
  target_link_libraries(_core PRIVATE graspxfer)
  # the private field lists and enum name tables (cpp/src/<layer>/fields.hpp, <layer>/enum_names.hpp)
  target_include_directories(_core PRIVATE ${PROJECT_SOURCE_DIR}/cpp/src)
  target_compile_definitions(_core PRIVATE GRASPXFER_VERSION_STRING="${PROJECT_VERSION}")
  graspxfer_set_warnings(_core)
  if(SKBUILD)
    install(TARGETS _core LIBRARY DESTINATION graspxfer COMPONENT python)
  elseif(GRASPXFER_INPLACE_EXTENSION)
    set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_SOURCE_DIR}/python/graspxfer)
  endif()
endif()

# ---------------------------------------------------------------- tests
# One GoogleTest executable per tests/cpp/test_*.cpp, each discovered by ctest.
if(GRASPXFER_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  set(GRASPXFER_CPP_TESTS
    arm canonical_form collision completion depth io kinematics parallel perception planner quality recognition
    orientation_search pose_refinement registration sampling segment shape_signature templates transfer)
  # `cmake --build <dir> --target graspxfer_tests` builds all of them (scripts/sanitize.sh).
  add_custom_target(graspxfer_tests)
  foreach(name ${GRASPXFER_CPP_TESTS})
    add_executable(test_${name} tests/cpp/test_${name}.cpp)
    add_dependencies(graspxfer_tests test_${name})
    # OpenMP as before the split (the tests were built with the library's private dependencies).
    target_link_libraries(test_${name} PRIVATE graspxfer GTest::gtest_main OpenMP::OpenMP_CXX)
    graspxfer_set_warnings(test_${name})
    gtest_discover_tests(test_${name} DISCOVERY_TIMEOUT 60)
  endforeach()
  # test_planner also tests the planner's internal stages (cpp/src/planner/stages.hpp).
  target_include_directories(test_planner PRIVATE ${GX_SRC})
  target_compile_definitions(test_io PRIVATE GRASPXFER_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data/real")
  target_compile_definitions(test_kinematics PRIVATE GRASPXFER_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  # No file of a layer includes a header of a layer above it (docs/design.md, "Layers").
  add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/tests/check_layering.cmake)
endif()
