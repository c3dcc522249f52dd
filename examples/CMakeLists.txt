# A program that uses an installed dynid: find_package(dynid) + dynid::dynid.
#   cmake -S examples -B build/example -DCMAKE_PREFIX_PATH=<dynid install prefix>
#   cmake --build build/example && build/example/train_export_run <shared dir> <work dir>
cmake_minimum_required(VERSION 3.25)
project(dynid_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(dynid 0.1 REQUIRED)
add_executable(train_export_run train_export_run.cpp)
target_link_libraries(train_export_run PRIVATE dynid::dynid)
