cmake_minimum_required(VERSION 3.21...4.0)
# The one version of ipilc: pyproject.toml reads it from here, ipilc.__version__ from the wheel's metadata.
project(ipilc VERSION 0.2.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

# What is built. At top level: everything (pip install .: the Python module only; the wheel holds
# it, the headers and the CMake package; a plain CMake build: firmware_sim, the C++ tests and the
# benchmark, which python -m ipilc bench finds through $IPILC_BENCH). As a subproject
# (add_subdirectory, FetchContent): only the ipilc::ipilc target, unless asked.
set(_ipilc_pip OFF)  # SKBUILD is 2 under scikit-build-core, which option() would take for OFF
if(SKBUILD)
  set(_ipilc_pip ON)
endif()
set(_ipilc_tools OFF)
if(PROJECT_IS_TOP_LEVEL AND NOT SKBUILD)
  set(_ipilc_tools ON)
endif()
option(IPILC_BUILD_PYTHON "Build the Python extension ipilc._core (on under pip install .)" ${_ipilc_pip})
option(IPILC_BUILD_BENCH "Build the C++ step benchmark ipilc_bench" ${_ipilc_tools})
option(IPILC_BUILD_FIRMWARE_SIM "Build firmware_sim" ${_ipilc_tools})
option(IPILC_BUILD_TESTS "Build the C++ tests" ${_ipilc_tools})
option(IPILC_INSTALL "Install the headers and the CMake package ipilc::ipilc" ${PROJECT_IS_TOP_LEVEL})
option(IPILC_EIGEN_FROM_PYTHON "Also look for cmeel-eigen in the site-packages of the Python found by CMake"
       ${PROJECT_IS_TOP_LEVEL})
# ASan + UBSan over everything below (tests/run.sh: build/asan); any report is fatal.
option(IPILC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# firmware_sim and the core templates with -fno-exceptions -fno-rtti -Wall -Wextra -Werror.
option(IPILC_EMBEDDED "Build firmware_sim and the core headers with the embedded flags" OFF)

# Eigen 3.4 (cmake/ipilcEigen.cmake): cmeel-eigen beside CMAKE_PREFIX_PATH (pip's build environment),
# the system's (libeigen3-dev), then cmeel-eigen in the site-packages of the Python that CMake finds
# (a plain build in a venv).
include(cmake/ipilcEigen.cmake)
ipilc_find_eigen()
if(NOT Eigen3_FOUND AND IPILC_EIGEN_FROM_PYTHON)
  find_package(Python COMPONENTS Interpreter QUIET)
  if(Python_EXECUTABLE)
    execute_process(
      COMMAND "${Python_EXECUTABLE}" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])"
      OUTPUT_VARIABLE _ipilc_purelib OUTPUT_STRIP_TRAILING_WHITESPACE)
    ipilc_find_eigen("${_ipilc_purelib}")
  endif()
endif()
if(NOT Eigen3_FOUND)
  message(FATAL_ERROR "${ipilc_eigen_message}")
endif()
message(STATUS "ipilc: Eigen ${Eigen3_VERSION} from ${Eigen3_DIR}")

# Where the package goes: a prefix (include/, share/cmake/ipilc/), or the wheel (site-packages/ipilc/).
include(GNUInstallDirs)
if(SKBUILD)
  set(IPILC_INSTALL_INCLUDEDIR ipilc/include)
  set(IPILC_INSTALL_CMAKEDIR ipilc/share/cmake/ipilc)
else()
  set(IPILC_INSTALL_INCLUDEDIR ${CMAKE_INSTALL_INCLUDEDIR})
  set(IPILC_INSTALL_CMAKEDIR ${CMAKE_INSTALL_DATADIR}/cmake/ipilc)
endif()

# The header-only library.
add_library(ipilc INTERFACE)
add_library(ipilc::ipilc ALIAS ipilc)
target_include_directories(ipilc INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
                                           $<INSTALL_INTERFACE:${IPILC_INSTALL_INCLUDEDIR}>)
target_compile_features(ipilc INTERFACE cxx_std_17)
target_link_libraries(ipilc INTERFACE Eigen3::Eigen)

if(IPILC_INSTALL)
  include(CMakePackageConfigHelpers)
  install(TARGETS ipilc EXPORT ipilcTargets)
  install(DIRECTORY cpp/include/ DESTINATION ${IPILC_INSTALL_INCLUDEDIR})
  install(EXPORT ipilcTargets NAMESPACE ipilc:: DESTINATION ${IPILC_INSTALL_CMAKEDIR})
  configure_package_config_file(cmake/ipilcConfig.cmake.in ${PROJECT_BINARY_DIR}/ipilcConfig.cmake
                                INSTALL_DESTINATION ${IPILC_INSTALL_CMAKEDIR})
  # 0.x: a minor version may break the API, so 0.2 accepts 0.2.y only.
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/ipilcConfigVersion.cmake
                                   COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES ${PROJECT_BINARY_DIR}/ipilcConfig.cmake ${PROJECT_BINARY_DIR}/ipilcConfigVersion.cmake
                cmake/ipilcEigen.cmake DESTINATION ${IPILC_INSTALL_CMAKEDIR})
endif()

if(IPILC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

if(IPILC_BUILD_PYTHON)
  # The Python extension ipilc._core (pip install .).
  set(PYBIND11_FINDPYTHON ON)
  find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  # One translation unit per bindings/expose_*.hpp, run<double> and run<float> apart: the compiler's
  # peak is about half of one unit's (docs/getting-started.md, Build). The two run units, the largest,
  # first and last, so that two jobs (make -j2) do not compile them at the same time.
  python_add_library(
    _core MODULE WITH_SOABI bindings/expose_run.cpp bindings/module.cpp bindings/expose_analysis.cpp
    bindings/expose_checks.cpp bindings/expose_gains.cpp bindings/expose_online.cpp bindings/expose_reference.cpp
    bindings/expose_types.cpp bindings/expose_run_float.cpp bindings/expose_mimo.cpp)
  target_link_libraries(_core PRIVATE ipilc pybind11::headers)
  install(TARGETS _core DESTINATION ipilc)
endif()
if(IPILC_BUILD_BENCH)
  # The C++ step benchmark (python -m ipilc bench runs it, named by $IPILC_BENCH); time it only in a
  # Release build. Not installed: the wheel does not carry it.
  add_subdirectory(cpp/bench)
endif()
if(IPILC_BUILD_FIRMWARE_SIM)
  add_subdirectory(firmware_sim)
elseif(IPILC_EMBEDDED)
  message(FATAL_ERROR "IPILC_EMBEDDED=ON builds firmware_sim: it needs IPILC_BUILD_FIRMWARE_SIM=ON")
endif()
if(IPILC_BUILD_TESTS)
  # C++ tests: cmake -S . -B build && cmake --build build && ctest --test-dir build.
  enable_testing()
  add_subdirectory(tests/cpp)
endif()
