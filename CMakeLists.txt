cmake_minimum_required(VERSION 3.25)
project(dynid VERSION 0.1.0 DESCRIPTION "Learning and identification of robot dynamics" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

option(DYNID_NATIVE "Generate code for this machine's CPU (-march=native); OFF for portable binaries" ON)
option(DYNID_WERROR "Treat compiler warnings as errors" OFF)
option(DYNID_BUILD_TESTS "Build the GoogleTest suites" ON)
option(DYNID_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
set(DYNID_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
set(DYNID_SHARED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared" CACHE PATH
    "Folder with the shared datasets, robots and reference data (tests read it; never copied)")

option(DYNID_FUZZ "Build only the libFuzzer targets of fuzz/ (needs clang; scripts/fuzz.sh)" OFF)

include(DynidDependencies)
include(DynidCompileOptions)

if(DYNID_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()

# ---- library: one static library per module, linked as docs/architecture.md's table says ----
configure_file(cmake/version.h.in "${CMAKE_CURRENT_BINARY_DIR}/include/dynid/core/version.h" @ONLY)
# The module map of docs/architecture.md, checked before any module compiles: a source or
# public header that includes a module its own may not use fails the build, naming the file.
# The per-module targets below enforce the same map at link time: a module links only the
# modules it may use, so a call into any other has no library to resolve it.
file(GLOB_RECURSE DYNID_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
file(GLOB_RECURSE DYNID_HEADERS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/include/dynid/*.h"
     "${CMAKE_CURRENT_SOURCE_DIR}/src/*.h")
set(DYNID_LAYERING_STAMP "${CMAKE_CURRENT_BINARY_DIR}/layering.stamp")
add_custom_command(OUTPUT "${DYNID_LAYERING_STAMP}"
  COMMAND "${CMAKE_COMMAND}" "-DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}"
          "-DSTAMP=${DYNID_LAYERING_STAMP}" -P "${CMAKE_CURRENT_SOURCE_DIR}/cmake/CheckLayering.cmake"
  DEPENDS ${DYNID_SOURCES} ${DYNID_HEADERS} "${CMAKE_CURRENT_SOURCE_DIR}/cmake/CheckLayering.cmake"
  COMMENT "Checking the module map (docs/architecture.md)")
add_custom_target(dynid_layering DEPENDS "${DYNID_LAYERING_STAMP}")

# Unity batches: the sources share one parse of Eigen, Ceres, CLI11 and the rest per batch, and
# one copy of their inline code. The cold build of the two suites of scripts/test.sh is most
# of CI's time. OFF gives one object per source (the tidy preset turns it off).
option(DYNID_UNITY_BUILD "Compile the library and the program in unity batches" ON)
# Sources per library batch. 0 puts every source of a module in one batch: a build with 0 shows
# every file-local name that two sources define alike, which any batching may bring together.
set(DYNID_UNITY_BATCH 4 CACHE STRING "Sources per unity batch of a module library (0: all in one)")

# dynid_module(<name> USES <modules...> EXTERNAL <targets...>): the library dynid_<name> from
# src/<name>/*.cpp. USES is the module's row of the map (cmake/CheckLayering.cmake); EXTERNAL
# the packages its sources or public headers include.
set(DYNID_MODULES "")
function(dynid_module name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "USES;EXTERNAL")
  file(GLOB sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/${name}/*.cpp")
  set(target dynid_${name})
  add_library(${target} STATIC ${sources})
  add_library(dynid::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(${target}
    PUBLIC "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include;${CMAKE_CURRENT_BINARY_DIR}/include>"
           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>"
    PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
  list(TRANSFORM arg_USES PREPEND dynid_)
  target_link_libraries(${target} PUBLIC ${arg_USES} ${arg_EXTERNAL})
  add_dependencies(${target} dynid_layering)
  dynid_set_compile_options(${target})
  if(DYNID_UNITY_BUILD)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${DYNID_UNITY_BATCH})
    # GCC takes a source #included by a unity file for a header and warns that a class with
    # external linkage holds a member of an anonymous-namespace type; in a .cpp that is intended.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      target_compile_options(${target} PRIVATE -Wno-subobject-linkage)
    endif()
  endif()
  set(DYNID_MODULES ${DYNID_MODULES} ${target} PARENT_SCOPE)
endfunction()

include(GNUInstallDirs)
# Bottom up, in the order of docs/architecture.md's table.
dynid_module(core EXTERNAL Eigen3::Eigen fmt::fmt Threads::Threads)
dynid_module(ad USES core)
dynid_module(nn USES ad core)
dynid_module(optim USES ad core)
dynid_module(io USES core EXTERNAL dynid::hdf5 nlohmann_json::nlohmann_json PkgConfig::TOMLPP)
dynid_module(data USES core io)
dynid_module(stats USES core EXTERNAL nlohmann_json::nlohmann_json)
dynid_module(plot USES core io)
dynid_module(rbd USES core EXTERNAL dynid::urdfdom nlohmann_json::nlohmann_json)
dynid_module(physics USES rbd data stats core)
dynid_module(train USES ad nn optim data stats io plot physics core EXTERNAL spdlog::spdlog)
dynid_module(ident USES rbd data stats io plot core EXTERNAL Ceres::ceres ${DYNID_NLOPT_TARGET})
dynid_module(observer USES data io plot core)
dynid_module(runtime USES nn train io core)
dynid_module(sim USES rbd ident data io stats runtime core EXTERNAL dynid::mujoco)
dynid_module(sweep USES train data stats io plot core)
dynid_module(reproduce USES sweep io core)
# The excitation design's tests follow NLopt runs whose paths depend on the last bit of every
# criterion evaluation; batching changes what GCC inlines (and fuses into FMAs) there. It is
# also the longest source: alone it balances the two cores better.
set_source_files_properties(src/ident/excitation.cpp TARGET_DIRECTORY dynid_ident
                            PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
# Every module directory must have its target: a new src/<module>/ is added above and to the map.
file(GLOB DYNID_SOURCE_MODULES LIST_DIRECTORIES true RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}/src"
     "${CMAKE_CURRENT_SOURCE_DIR}/src/*")
foreach(module IN LISTS DYNID_SOURCE_MODULES)
  if(IS_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/src/${module}" AND NOT TARGET dynid_${module})
    message(FATAL_ERROR "src/${module}/ has no library target: add dynid_module(${module} ...) "
                        "to CMakeLists.txt and its row to cmake/CheckLayering.cmake")
  endif()
endforeach()
# dynid: the whole library, for the program, the tests and users (dynid::dynid).
add_library(dynid INTERFACE)
target_link_libraries(dynid INTERFACE ${DYNID_MODULES})

# ---- the dynid program: one file per subcommand, self-registering ----------------------------
file(GLOB DYNID_APP_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/apps/dynid/*.cpp")
add_executable(dynid_cli ${DYNID_APP_SOURCES})
set_target_properties(dynid_cli PROPERTIES OUTPUT_NAME dynid RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
target_link_libraries(dynid_cli PRIVATE dynid CLI11::CLI11)
# `dynid reproduce` finds the study manifests here unless installed or told otherwise.
target_compile_definitions(dynid_cli PRIVATE
                           DYNID_DEFAULT_EXPERIMENTS="${CMAKE_CURRENT_SOURCE_DIR}/experiments")
dynid_set_compile_options(dynid_cli)
# --help names the manual page; an installed program finds <prefix>/share/doc/dynid first.
target_compile_definitions(dynid_cli PRIVATE DYNID_SOURCE_DOCS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/docs")
if(DYNID_UNITY_BUILD)
  # CLI11 is header-only: one batch compiles its inline code once instead of once per command.
  set_target_properties(dynid_cli PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
endif()
# The figure-drawing script sits beside the program as it will when installed
# (<prefix>/bin/dynid, <prefix>/share/dynid/dynid_plot.py).
configure_file(share/dynid_plot.py "${CMAKE_BINARY_DIR}/share/dynid/dynid_plot.py" COPYONLY)

if(DYNID_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DYNID_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

# ---- install: find_package(dynid) + dynid::dynid (docs/export.md) ---------------------------
# Kept apart from the build settings above. The module libraries' include folders are
# build-tree paths; the installed package sees <prefix>/include instead (dynid_module above).
# dynid::dynid links every module; dynid::<module> (e.g. dynid::runtime) links one and what it uses.
include(CMakePackageConfigHelpers)
install(TARGETS dynid ${DYNID_MODULES} dynid_hdf5 dynid_urdfdom dynid_mujoco EXPORT dynidTargets
        ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}")
install(TARGETS dynid_cli RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
install(FILES share/dynid_plot.py DESTINATION "${CMAKE_INSTALL_DATADIR}/dynid")
install(DIRECTORY docs/ DESTINATION "${CMAKE_INSTALL_DOCDIR}")
install(DIRECTORY include/dynid DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/include/dynid/core/version.h"
        DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/dynid/core")
set(DYNID_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/dynid")
install(EXPORT dynidTargets NAMESPACE dynid:: DESTINATION "${DYNID_CMAKE_DIR}")
configure_package_config_file(cmake/dynidConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/dynidConfig.cmake" INSTALL_DESTINATION "${DYNID_CMAKE_DIR}")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/dynidConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/dynidConfig.cmake"
              "${CMAKE_CURRENT_BINARY_DIR}/dynidConfigVersion.cmake"
        DESTINATION "${DYNID_CMAKE_DIR}")
# One test builds and runs examples/ against an installed tree (not under the sanitizers: the
# installed library would carry their flags into the example's build).
if(DYNID_BUILD_TESTS AND NOT DYNID_SANITIZE)
  add_test(NAME dynid_installed_example
           COMMAND "${CMAKE_COMMAND}" "-DBUILD_DIR=${CMAKE_BINARY_DIR}"
                   "-DSOURCE_DIR=${CMAKE_SOURCE_DIR}" "-DWORK_DIR=${CMAKE_BINARY_DIR}/installed-example"
                   "-DSHARED_DIR=${DYNID_SHARED_DIR}" "-DGENERATOR=${CMAKE_GENERATOR}"
                   "-DCXX=${CMAKE_CXX_COMPILER}"
                   -P "${CMAKE_SOURCE_DIR}/examples/run_installed_example.cmake")
  set_tests_properties(dynid_installed_example PROPERTIES LABELS install TIMEOUT 1200)
endif()
