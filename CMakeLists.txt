cmake_minimum_required(VERSION 3.15...4.0)
project(ipilc VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

# Eigen 3.4: Debian's libeigen3-dev, or cmeel-eigen's headers in the Python environment's
# site-packages/cmeel.prefix (the build requirement of `pip install .`).
find_package(Python COMPONENTS Interpreter QUIET)
if(Python_EXECUTABLE)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    OUTPUT_VARIABLE IPILC_PURELIB OUTPUT_STRIP_TRAILING_WHITESPACE)
  list(APPEND CMAKE_PREFIX_PATH "${IPILC_PURELIB}/cmeel.prefix")
endif()
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# The header-only library.
add_library(ipilc INTERFACE)
add_library(ipilc::ipilc ALIAS ipilc)
target_include_directories(ipilc INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/include)
target_link_libraries(ipilc INTERFACE Eigen3::Eigen)

if(SKBUILD)
  # The Python extension ipilc._core (pip install .).
  set(PYBIND11_FINDPYTHON ON)
  find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  python_add_library(_core MODULE bindings/module.cpp WITH_SOABI)
  target_link_libraries(_core PRIVATE ipilc pybind11::headers)
  install(TARGETS _core DESTINATION ipilc)
  # The C++ step benchmark, installed into the package for `python -m ipilc bench` (Release flags).
  add_subdirectory(cpp/bench)
  install(TARGETS ipilc_bench DESTINATION ipilc/bin)
else()
  # ASan + UBSan over everything below (tests/run.sh: build/asan); any report is fatal.
  option(IPILC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
  if(IPILC_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined)
  endif()
  # firmware_sim (C++ only); IPILC_EMBEDDED=ON: it and the core templates with -fno-exceptions
  # -fno-rtti -Wall -Wextra -Werror (firmware_sim/CMakeLists.txt).
  option(IPILC_EMBEDDED "Build firmware_sim and the core headers with the embedded flags" OFF)
  add_subdirectory(firmware_sim)
  # C++ tests (a plain CMake build: cmake -S . -B build && cmake --build build && ctest --test-dir build).
  option(IPILC_BUILD_TESTS "Build the C++ tests" ON)
  if(IPILC_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests/cpp)
  endif()
  # The C++ step benchmark (build/<dir>/cpp/bench/ipilc_bench); time it only in a Release build.
  option(IPILC_BUILD_BENCH "Build the C++ benchmark" ON)
  if(IPILC_BUILD_BENCH)
    add_subdirectory(cpp/bench)
  endif()
endif()
