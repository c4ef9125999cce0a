# Finds every dependency of the core; the package config repeats these with find_dependency.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
# Debian's PCL/VTK config needs MPI::MPI_C to exist before find_package(PCL).
find_package(MPI QUIET COMPONENTS C)
find_package(PCL 1.10 REQUIRED COMPONENTS common kdtree search filters segmentation io features sample_consensus octree)
find_package(fcl REQUIRED)
find_package(orocos_kdl REQUIRED)
find_package(urdfdom REQUIRED)
# Header-only; used inside the library only, so the exported target does not mention it.
find_package(nlohmann_json 3 REQUIRED)
# Planner configs in YAML.
find_package(yaml-cpp REQUIRED)

# Each layer target in CMakeLists.txt links the ones its own files include.
