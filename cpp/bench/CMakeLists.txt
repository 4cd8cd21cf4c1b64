# ipilc_bench: the C++ step benchmark (python -m ipilc bench runs it). Timings mean something only
# in a Release build (-O3 -DNDEBUG); the top-level CMakeLists builds it in both branches.
add_executable(ipilc_bench bench.cpp)
target_link_libraries(ipilc_bench PRIVATE ipilc)

# DAQP (Arnström, Bemporad and Axehill 2022; MIT licence), a dual active-set QP solver in C, for the
# sample-QP comparison ("qp_vs_daqp" in the JSON): its C sources, csrc/ of the daqp sdist on PyPI,
# built here as a static library that only ipilc_bench links (the library never sees it). The sdist
# is pinned by version and SHA-256, so that every build times the same solver; it is fetched from
# PyPI's file host, else through pip download (pip's own index and proxy settings), or read from
# IPILC_DAQP_SDIST. When none of these gives it, ipilc_bench is built without the comparison and
# says so in its JSON ("qp_vs_daqp": {"error": ...}); IPILC_DAQP_FOUND in the cache says which.
option(IPILC_BENCH_DAQP "Build DAQP's C library into ipilc_bench for the sample-QP comparison" ON)
set(IPILC_DAQP_SDIST "" CACHE FILEPATH "A local daqp-0.11.0.tar.gz (else it is downloaded)")
set(_daqp_version 0.11.0)
set(_daqp_sha256 2f27baf18d2acca14186498e651b34e0bed455627e777d3fd8ba655e7e40f920)
set(_daqp_url
    https://files.pythonhosted.org/packages/c2/5d/6ae925a74c02e68a1356a49261dc42af98fa1cda75c16428e49cb7b1f0f9/daqp-${_daqp_version}.tar.gz
)
set(_daqp_dir ${CMAKE_CURRENT_BINARY_DIR}/daqp)
set(_daqp_tgz ${_daqp_dir}/daqp-${_daqp_version}.tar.gz)
set(_daqp_src ${_daqp_dir}/daqp-${_daqp_version}/csrc)
set(_daqp_error "")

function(_ipilc_daqp_hash_ok file out)
  set(ok FALSE)
  if(EXISTS "${file}")
    file(SHA256 "${file}" h)
    if(h STREQUAL "${_daqp_sha256}")
      set(ok TRUE)
    endif()
  endif()
  set(${out} ${ok} PARENT_SCOPE)
endfunction()

if(IPILC_BENCH_DAQP AND NOT EXISTS ${_daqp_src}/src/daqp.c)
  file(MAKE_DIRECTORY ${_daqp_dir})
  if(IPILC_DAQP_SDIST)
    configure_file(${IPILC_DAQP_SDIST} ${_daqp_tgz} COPYONLY)
  endif()
  _ipilc_daqp_hash_ok(${_daqp_tgz} _ok)
  if(NOT _ok)
    file(DOWNLOAD ${_daqp_url} ${_daqp_tgz} STATUS _st TIMEOUT 60)
    _ipilc_daqp_hash_ok(${_daqp_tgz} _ok)
  endif()
  if(NOT _ok)
    find_package(Python COMPONENTS Interpreter QUIET)
    if(Python_EXECUTABLE)
      message(STATUS "ipilc_bench: ${_daqp_url} not fetched (${_st}); trying pip download daqp==${_daqp_version}")
      file(REMOVE ${_daqp_tgz})
      execute_process(COMMAND ${Python_EXECUTABLE} -m pip download --no-deps --no-binary :all: daqp==${_daqp_version}
                              -d ${_daqp_dir} RESULT_VARIABLE _rc OUTPUT_QUIET ERROR_QUIET)
      _ipilc_daqp_hash_ok(${_daqp_tgz} _ok)
    endif()
  endif()
  if(_ok)
    file(ARCHIVE_EXTRACT INPUT ${_daqp_tgz} DESTINATION ${_daqp_dir})
  endif()
endif()

if(NOT IPILC_BENCH_DAQP)
  set(_daqp_error "built with IPILC_BENCH_DAQP=OFF")
elseif(NOT EXISTS ${_daqp_src}/src/daqp.c)
  set(_daqp_error "the daqp ${_daqp_version} sdist could not be obtained at configure time (PyPI, pip download, IPILC_DAQP_SDIST)")
endif()

if(_daqp_error STREQUAL "")
  enable_language(C)
  file(GLOB _daqp_c ${_daqp_src}/src/*.c)
  add_library(ipilc_daqp STATIC ${_daqp_c})
  target_include_directories(ipilc_daqp SYSTEM PUBLIC ${_daqp_src}/include)
  set_target_properties(ipilc_daqp PROPERTIES C_STANDARD 99 POSITION_INDEPENDENT_CODE ON)
  target_compile_options(ipilc_daqp PRIVATE -w)  # third-party code: its warnings are not ours
  find_library(_ipilc_libm m)
  if(_ipilc_libm)
    target_link_libraries(ipilc_daqp PUBLIC ${_ipilc_libm})
  endif()
  # The DAQP side of the comparison in its own translation unit (bench.cpp takes minutes to compile).
  target_sources(ipilc_bench PRIVATE bench_daqp.cpp)
  target_link_libraries(ipilc_bench PRIVATE ipilc_daqp)
  target_compile_definitions(ipilc_bench PRIVATE IPILC_BENCH_DAQP_VERSION="${_daqp_version}")
  set(IPILC_DAQP_FOUND 1 CACHE INTERNAL "ipilc_bench has the DAQP comparison")
  message(STATUS "ipilc_bench: DAQP ${_daqp_version} (C sources of the PyPI sdist) for the sample-QP comparison")
else()
  target_compile_definitions(ipilc_bench PRIVATE IPILC_BENCH_DAQP_ERROR="${_daqp_error}")
  set(IPILC_DAQP_FOUND 0 CACHE INTERNAL "ipilc_bench has the DAQP comparison")
  message(WARNING "ipilc_bench: without the DAQP comparison: ${_daqp_error}")
endif()
