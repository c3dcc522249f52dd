# Every dependency is a Debian 12 package (scripts/install-deps.sh installs them all).
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)           # brings SuiteSparse, glog, gflags
find_package(NLopt 2.7 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS CXX)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(urdfdom REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# HDF5's CMake config from Debian exposes variables, not a target: wrap them.
if(NOT TARGET dynid::hdf5)
  add_library(dynid_hdf5 INTERFACE)
  target_include_directories(dynid_hdf5 SYSTEM INTERFACE ${HDF5_INCLUDE_DIRS})
  target_link_libraries(dynid_hdf5 INTERFACE ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES})
  target_compile_definitions(dynid_hdf5 INTERFACE ${HDF5_DEFINITIONS})
  add_library(dynid::hdf5 ALIAS dynid_hdf5)
endif()

# urdfdom exports plain variables too.
if(NOT TARGET dynid::urdfdom)
  add_library(dynid_urdfdom INTERFACE)
  target_include_directories(dynid_urdfdom SYSTEM INTERFACE ${urdfdom_INCLUDE_DIRS})
  target_link_libraries(dynid_urdfdom INTERFACE ${urdfdom_LIBRARIES})
  add_library(dynid::urdfdom ALIAS dynid_urdfdom)
endif()

# MuJoCo (Debian's libmujoco-dev 2.2.2): the contact engine of the hexapod-leg simulator and the
# independent inverse-dynamics cross-check of rbd. Its CMake config names a qhull include folder
# that need not exist, so the header and the library are found directly.
if(NOT TARGET dynid::mujoco)
  find_path(DYNID_MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
  find_library(DYNID_MUJOCO_LIBRARY NAMES mujoco REQUIRED)
  add_library(dynid_mujoco INTERFACE)
  target_include_directories(dynid_mujoco SYSTEM INTERFACE "${DYNID_MUJOCO_INCLUDE_DIR}")
  target_link_libraries(dynid_mujoco INTERFACE "${DYNID_MUJOCO_LIBRARY}")
  add_library(dynid::mujoco ALIAS dynid_mujoco)
endif()

if(TARGET NLopt::nlopt)
  set(DYNID_NLOPT_TARGET NLopt::nlopt)
else()
  set(DYNID_NLOPT_TARGET ${NLOPT_LIBRARIES})
endif()

set(DYNID_DEPENDENCIES
  Eigen3::Eigen Ceres::ceres ${DYNID_NLOPT_TARGET} dynid::hdf5 dynid::urdfdom
  fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json PkgConfig::TOMLPP Threads::Threads
  dynid::mujoco)
