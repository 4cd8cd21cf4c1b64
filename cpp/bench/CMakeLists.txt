# ipilc_bench: the C++ step benchmark (python -m ipilc bench runs it). Timings mean something only
# in a Release build (-O3 -DNDEBUG); the top-level CMakeLists builds it in both branches.
add_executable(ipilc_bench bench.cpp)
target_link_libraries(ipilc_bench PRIVATE ipilc)
