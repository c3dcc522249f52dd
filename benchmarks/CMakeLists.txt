# Google Benchmark programs: benchmarks/<name>_benchmark.cpp -> dynid_<name>_benchmark.
find_package(benchmark REQUIRED)
file(GLOB bench_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_benchmark.cpp")
foreach(src IN LISTS bench_sources)
  get_filename_component(name "${src}" NAME_WE)
  add_executable(dynid_${name} "${src}")
  target_link_libraries(dynid_${name} PRIVATE dynid benchmark::benchmark)
  target_compile_definitions(dynid_${name} PRIVATE DYNID_SHARED_DIR="${DYNID_SHARED_DIR}")
  dynid_set_compile_options(dynid_${name})
endforeach()
if(TARGET dynid_runtime_benchmark)
  target_link_libraries(dynid_runtime_benchmark PRIVATE ${CMAKE_DL_LIBS})  # dlopen of the exported C
endif()
