# One GoogleTest executable per module: tests/<module>/*_test.cpp -> dynid_<module>_tests.
find_package(GTest REQUIRED)
include(GoogleTest)

# tests/common: helpers shared by test programs, not a module. The counting operator new goes
# only into the programs that assert "no allocation" (it replaces ASan's own operator new).
set(DYNID_COUNTED_ALLOCATION_MODULES ad nn runtime train)

# Each test program compiles its sources in batches of a few files (one GoogleTest/Eigen parse
# and one set of template instantiations per batch): the cold build of the two suites that
# scripts/test.sh runs is the larger part of CI's time.
option(DYNID_UNITY_TESTS "Compile test sources in unity batches" ON)
set(DYNID_UNITY_TEST_BATCH 4 CACHE STRING "Test sources per unity batch")

file(GLOB DYNID_TEST_MODULES LIST_DIRECTORIES true RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}"
     CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*")
foreach(module IN LISTS DYNID_TEST_MODULES)
  if(NOT IS_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/${module}" OR module STREQUAL "common")
    continue()
  endif()
  file(GLOB module_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cpp")
  # Tests against a real Slurm cluster get a program of their own that needs the cluster fixture.
  list(FILTER module_sources EXCLUDE REGEX "/slurm_test\\.cpp$")
  if(NOT module_sources)
    continue()
  endif()
  set(target dynid_${module}_tests)
  add_executable(${target} ${module_sources})
  if(module IN_LIST DYNID_COUNTED_ALLOCATION_MODULES)
    target_sources(${target} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/common/counting_allocator.cpp")
  endif()
  target_link_libraries(${target} PRIVATE dynid GTest::gtest GTest::gmock GTest::gtest_main)
  target_include_directories(${target} PRIVATE "${CMAKE_SOURCE_DIR}/src" "${CMAKE_CURRENT_SOURCE_DIR}")
  if(DYNID_UNITY_TESTS)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON
                                               UNITY_BUILD_BATCH_SIZE ${DYNID_UNITY_TEST_BATCH})
    set_source_files_properties("${CMAKE_CURRENT_SOURCE_DIR}/common/counting_allocator.cpp"
                                PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
  endif()
  target_compile_definitions(${target} PRIVATE
    DYNID_SHARED_DIR="${DYNID_SHARED_DIR}"
    DYNID_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    DYNID_CLI_PATH="$<TARGET_FILE:dynid_cli>")
  add_dependencies(${target} dynid_cli)
  dynid_set_compile_options(${target})
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS ${module} ENVIRONMENT "DYNID_SHARED_DIR=${DYNID_SHARED_DIR}")
endforeach()

# A one-node Slurm cluster (scripts/slurm-local.sh) for the tests of the Slurm backend: ctest
# starts it before them and stops it after, in both suites.
set(DYNID_SLURM_DIR "${CMAKE_BINARY_DIR}/slurm-cluster")
add_executable(dynid_sweep_slurm_tests "${CMAKE_CURRENT_SOURCE_DIR}/sweep/slurm_test.cpp")
target_link_libraries(dynid_sweep_slurm_tests PRIVATE dynid GTest::gtest GTest::gmock GTest::gtest_main)
target_include_directories(dynid_sweep_slurm_tests PRIVATE "${CMAKE_SOURCE_DIR}/src" "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_definitions(dynid_sweep_slurm_tests PRIVATE
  DYNID_SHARED_DIR="${DYNID_SHARED_DIR}"
  DYNID_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  DYNID_CLI_PATH="$<TARGET_FILE:dynid_cli>"
  DYNID_SLURM_CONF="${DYNID_SLURM_DIR}/slurm.conf")
add_dependencies(dynid_sweep_slurm_tests dynid_cli)
dynid_set_compile_options(dynid_sweep_slurm_tests)
add_test(NAME slurm_cluster_start COMMAND "${CMAKE_SOURCE_DIR}/scripts/slurm-local.sh" start "${DYNID_SLURM_DIR}")
add_test(NAME slurm_cluster_stop COMMAND "${CMAKE_SOURCE_DIR}/scripts/slurm-local.sh" stop "${DYNID_SLURM_DIR}")
set_tests_properties(slurm_cluster_start PROPERTIES FIXTURES_SETUP slurm_cluster LABELS sweep)
set_tests_properties(slurm_cluster_stop PROPERTIES FIXTURES_CLEANUP slurm_cluster LABELS sweep)
gtest_discover_tests(dynid_sweep_slurm_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS sweep FIXTURES_REQUIRED slurm_cluster RUN_SERIAL TRUE
                     ENVIRONMENT "DYNID_SHARED_DIR=${DYNID_SHARED_DIR}")
# The runtime tests compile the exported C++ headers with this build's compiler and Eigen.
if(TARGET dynid_runtime_tests)
  get_target_property(dynid_eigen_dirs Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  list(GET dynid_eigen_dirs 0 dynid_eigen_dir)
  target_compile_definitions(dynid_runtime_tests PRIVATE
    DYNID_CXX_COMPILER="${CMAKE_CXX_COMPILER}" DYNID_EIGEN_DIR="${dynid_eigen_dir}")
endif()

# The module map as a build rule (cmake/CheckLayering.cmake) refuses forbidden includes.
add_test(NAME layering_check_refuses_forbidden_includes
         COMMAND "${CMAKE_COMMAND}" "-DCHECK=${PROJECT_SOURCE_DIR}/cmake/CheckLayering.cmake"
                 "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}"
                 -P "${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layering_test.cmake")
set_tests_properties(layering_check_refuses_forbidden_includes PROPERTIES LABELS core)

# The same map at link time (cmake/check_link_layering.py over the module libraries): the real
# libraries keep to it, and a map with runtime's row cut to core is refused, naming the call.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME link_layering_holds
         COMMAND "${Python3_EXECUTABLE}" "${PROJECT_SOURCE_DIR}/cmake/check_link_layering.py"
                 "${PROJECT_SOURCE_DIR}/cmake/CheckLayering.cmake" "$<TARGET_FILE_DIR:dynid_core>")
add_test(NAME link_layering_refuses_a_call_outside_the_map
         COMMAND sh -c "sed 's/^set(uses_runtime .*/set(uses_runtime core)/' \"$0\" > \"$1/cut_map.cmake\" && ! \"$2\" \"$3\" \"$1/cut_map.cmake\" \"$4\" > \"$1/cut_map.out\" 2>&1 && grep -q '^  runtime calls dynid::' \"$1/cut_map.out\""
                 "${PROJECT_SOURCE_DIR}/cmake/CheckLayering.cmake" "${CMAKE_CURRENT_BINARY_DIR}"
                 "${Python3_EXECUTABLE}" "${PROJECT_SOURCE_DIR}/cmake/check_link_layering.py"
                 "$<TARGET_FILE_DIR:dynid_core>")
set_tests_properties(link_layering_holds link_layering_refuses_a_call_outside_the_map
                     PROPERTIES LABELS core)
