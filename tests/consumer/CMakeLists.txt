# A C++ project outside ipilc that uses it, the way the README tells (tests/python/test_cmake_package.py):
#   find_package:   cmake -S tests/consumer -B b -DCMAKE_PREFIX_PATH=<install prefix>
#                   (or -Dipilc_DIR=$(python -c 'import ipilc; print(ipilc.get_cmake_dir())'))
#   add_subdirectory: cmake -S tests/consumer -B b -DIPILC_SOURCE_DIR=<ipilc checkout>
# It builds EXAMPLE (a C++ source file: the test passes the README's example) as `example`.
cmake_minimum_required(VERSION 3.21...4.0)
project(ipilc_consumer LANGUAGES CXX)

set(EXAMPLE "" CACHE FILEPATH "the C++ source to build against ipilc")
set(IPILC_SOURCE_DIR "" CACHE PATH "an ipilc source tree to add_subdirectory (empty: find_package)")

if(IPILC_SOURCE_DIR)
  add_subdirectory(${IPILC_SOURCE_DIR} ipilc)
else()
  find_package(ipilc 0.2 CONFIG REQUIRED)
endif()
message(STATUS "consumer: Eigen from ${Eigen3_DIR}")

add_executable(example ${EXAMPLE})
target_link_libraries(example PRIVATE ipilc::ipilc)
target_compile_options(example PRIVATE -Wall -Wextra -Werror)
