cmake_minimum_required(VERSION 3.18)
# The one version number of graspxfer; pyproject.toml reads it from here.
project(graspxfer VERSION 0.1.0 LANGUAGES C CXX)

option(GRASPXFER_BUILD_TESTS "Build the GoogleTest suite" ON)
option(GRASPXFER_BUILD_PYTHON "Build the Python extension module graspxfer._core" ON)
option(GRASPXFER_BUILD_BENCHMARKS "Build the C++ benchmarks" OFF)
option(GRASPXFER_INPLACE_EXTENSION "Put _core next to python/graspxfer (PYTHONPATH=python for development)" ON)
option(BUILD_SHARED_LIBS "Build libgraspxfer as a shared library" OFF)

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
file(GLOB_RECURSE GRASPXFER_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cpp/src/*.cpp)
add_library(graspxfer ${GRASPXFER_SOURCES})
add_library(graspxfer::graspxfer ALIAS graspxfer)
target_include_directories(graspxfer PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/cpp/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(graspxfer PUBLIC Eigen3::Eigen PRIVATE ${GRASPXFER_PRIVATE_DEPS})
target_include_directories(graspxfer PRIVATE ${PROJECT_SOURCE_DIR}/cpp/src)
target_include_directories(graspxfer SYSTEM PRIVATE ${GRASPXFER_PRIVATE_INCLUDES})
target_compile_definitions(graspxfer PRIVATE ${GRASPXFER_PRIVATE_DEFINITIONS})
graspxfer_set_warnings(graspxfer)
set_target_properties(graspxfer PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})

configure_file(cmake/version.hpp.in ${PROJECT_BINARY_DIR}/include/graspxfer/version.hpp @ONLY)
# The shipped robot URDFs, compiled into the library (Robot::fanuc_lr_mate_200id_7l()).
include(cmake/GraspxferEmbeddedData.cmake)

# ---------------------------------------------------------------- install + export
if(NOT SKBUILD)
  install(TARGETS graspxfer EXPORT graspxferTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY cpp/include/graspxfer ${PROJECT_BINARY_DIR}/include/graspxfer
    DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY python/graspxfer/data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/graspxfer OPTIONAL)
  install(EXPORT graspxferTargets NAMESPACE graspxfer::
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/graspxfer)
  configure_package_config_file(cmake/graspxferConfig.cmake.in
    ${PROJECT_BINARY_DIR}/graspxferConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/graspxfer)
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/graspxferConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/graspxferConfig.cmake ${PROJECT_BINARY_DIR}/graspxferConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/graspxfer)
endif()

# ---------------------------------------------------------------- python
if(GRASPXFER_BUILD_PYTHON)
  find_package(Python 3.8 REQUIRED COMPONENTS Interpreter Development.Module)
  if(NOT pybind11_DIR)
    execute_process(COMMAND ${Python_EXECUTABLE} -m pybind11 --cmakedir
      OUTPUT_VARIABLE pybind11_DIR OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  endif()
  find_package(pybind11 2.10 CONFIG REQUIRED)
  file(GLOB GRASPXFER_BINDINGS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bindings/*.cpp)
  pybind11_add_module(_core ${GRASPXFER_BINDINGS})
  target_link_libraries(_core PRIVATE graspxfer)
  target_compile_definitions(_core PRIVATE GRASPXFER_VERSION_STRING="${PROJECT_VERSION}")
  graspxfer_set_warnings(_core)
  if(SKBUILD)
    install(TARGETS _core LIBRARY DESTINATION graspxfer COMPONENT python)
  elseif(GRASPXFER_INPLACE_EXTENSION)
    set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_SOURCE_DIR}/python/graspxfer)
  endif()
endif()

# ---------------------------------------------------------------- tests
if(GRASPXFER_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  file(GLOB GRASPXFER_TEST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/cpp/*.cpp)
  add_executable(graspxfer_tests ${GRASPXFER_TEST_SOURCES})
  target_link_libraries(graspxfer_tests PRIVATE graspxfer GTest::gtest_main ${GRASPXFER_PRIVATE_DEPS})
  target_include_directories(graspxfer_tests SYSTEM PRIVATE ${GRASPXFER_PRIVATE_INCLUDES})
  target_compile_definitions(graspxfer_tests PRIVATE
    GRASPXFER_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data/real"
    GRASPXFER_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/python/graspxfer/data")
  graspxfer_set_warnings(graspxfer_tests)
  include(GoogleTest)
  gtest_discover_tests(graspxfer_tests DISCOVERY_TIMEOUT 60)
endif()

if(GRASPXFER_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB GRASPXFER_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/benchmarks/*.cpp)
  foreach(src ${GRASPXFER_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE graspxfer benchmark::benchmark)
  endforeach()
endif()

# The CPD kernels are written to vectorise; let the compiler fuse multiply-adds there, and treat
# floating-point compares as non-trapping so that the clamps in their loops can be vectorised.
set_source_files_properties(${PROJECT_SOURCE_DIR}/cpp/src/registration/cpd_kernels_generic.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=fast;-fno-trapping-math")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(${PROJECT_SOURCE_DIR}/cpp/src/registration/cpd_kernels_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-ffp-contract=fast;-fno-trapping-math")
  set_source_files_properties(${PROJECT_SOURCE_DIR}/cpp/src/registration/cpd_kernels_avx512.cpp PROPERTIES
    COMPILE_OPTIONS "-mavx512f;-mfma;-mprefer-vector-width=512;-ffp-contract=fast;-fno-trapping-math;-Wno-maybe-uninitialized")
endif()
