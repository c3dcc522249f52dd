# libFuzzer targets (clang, -fsanitize=fuzzer,address,undefined) for dynid's readers of
# untrusted files. Configured from the top level with -DDYNID_FUZZ=ON, which builds nothing
# else: only the sources the targets need are compiled, once, into one static library.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "DYNID_FUZZ needs clang: -DCMAKE_CXX_COMPILER=clang++-14")
endif()

set(DYNID_FUZZ_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all
                     -fno-omit-frame-pointer -g -O1)
configure_file(${CMAKE_SOURCE_DIR}/cmake/version.h.in
               "${CMAKE_BINARY_DIR}/include/dynid/core/version.h" @ONLY)
add_library(dynid_fuzz_lib STATIC
  ${CMAKE_SOURCE_DIR}/src/ad/activation.cpp
  ${CMAKE_SOURCE_DIR}/src/ad/parallel.cpp
  ${CMAKE_SOURCE_DIR}/src/core/atomic_file.cpp
  ${CMAKE_SOURCE_DIR}/src/core/build_info.cpp
  ${CMAKE_SOURCE_DIR}/src/core/read_file.cpp
  ${CMAKE_SOURCE_DIR}/src/data/columns.cpp
  ${CMAKE_SOURCE_DIR}/src/data/hdf5_io.cpp
  ${CMAKE_SOURCE_DIR}/src/data/normalizer.cpp
  ${CMAKE_SOURCE_DIR}/src/data/reader.cpp
  ${CMAKE_SOURCE_DIR}/src/data/sampling.cpp
  ${CMAKE_SOURCE_DIR}/src/data/text_io.cpp
  ${CMAKE_SOURCE_DIR}/src/data/trajectory.cpp
  ${CMAKE_SOURCE_DIR}/src/io/config.cpp
  ${CMAKE_SOURCE_DIR}/src/io/h5_file.cpp
  ${CMAKE_SOURCE_DIR}/src/io/h5_vlen.cpp
  ${CMAKE_SOURCE_DIR}/src/io/model_file.cpp
  ${CMAKE_SOURCE_DIR}/src/nn/model_kind.cpp
  ${CMAKE_SOURCE_DIR}/src/optim/adam.cpp
  ${CMAKE_SOURCE_DIR}/src/physics/physics_options.cpp
  ${CMAKE_SOURCE_DIR}/src/train/train_config.cpp)
target_include_directories(dynid_fuzz_lib
  PUBLIC "${CMAKE_SOURCE_DIR}/include" "${CMAKE_BINARY_DIR}/include"
  PRIVATE "${CMAKE_SOURCE_DIR}/src")
target_link_libraries(dynid_fuzz_lib PUBLIC Eigen3::Eigen dynid::hdf5 fmt::fmt spdlog::spdlog
                                            nlohmann_json::nlohmann_json PkgConfig::TOMLPP
                                            Threads::Threads)
# Coverage instrumentation without libFuzzer's main: the seed writer links the same library.
target_compile_options(dynid_fuzz_lib PUBLIC ${DYNID_FUZZ_FLAGS} PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(dynid_fuzz_lib PUBLIC -fsanitize=address,undefined)

set(DYNID_FUZZ_TARGETS text_reader_fuzz config_fuzz model_file_fuzz hdf5_data_fuzz)
foreach(t IN LISTS DYNID_FUZZ_TARGETS)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE dynid_fuzz_lib)
  target_compile_options(${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()

# Writes the seed corpora (fuzz/README.md): small files dynid writes itself, cuts of the shared
# recordings and the repository's configurations.
add_executable(dynid_fuzz_seeds make_seeds.cpp)
target_link_libraries(dynid_fuzz_seeds PRIVATE dynid_fuzz_lib)
target_compile_options(dynid_fuzz_seeds PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(dynid_fuzz_seeds PRIVATE -fsanitize=fuzzer-no-link)
