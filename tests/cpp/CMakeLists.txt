# C++ tests, run by ctest. test_no_malloc needs live Eigen asserts: -UNDEBUG keeps them in any build type.
foreach(name test_instantiations test_no_malloc)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ipilc)
  add_test(NAME ${name} COMMAND ${name})
endforeach()
target_compile_options(test_no_malloc PRIVATE -UNDEBUG)
