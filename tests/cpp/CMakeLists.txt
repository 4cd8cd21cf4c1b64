# C++ tests, run by ctest. test_no_malloc needs live Eigen asserts: -UNDEBUG keeps them in any build type.
foreach(name test_instantiations test_no_malloc test_mimo test_output_limits)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ipilc)
  add_test(NAME ${name} COMMAND ${name})
endforeach()
target_compile_options(test_no_malloc PRIVATE -UNDEBUG)
target_compile_options(test_mimo PRIVATE -UNDEBUG)
target_compile_options(test_output_limits PRIVATE -UNDEBUG)
# test_embedded: firmware_sim's run (firmware_sim/sim.hpp) with the heap closed, faults, float.
add_executable(test_embedded test_embedded.cpp)
target_link_libraries(test_embedded PRIVATE ipilc)
target_include_directories(test_embedded PRIVATE ${PROJECT_SOURCE_DIR}/firmware_sim)
target_compile_options(test_embedded PRIVATE -UNDEBUG)
add_test(NAME test_embedded COMMAND test_embedded)
# test_retained: firmware_sim/retained.hpp, the learned state across a reset.
add_executable(test_retained test_retained.cpp)
target_link_libraries(test_retained PRIVATE ipilc)
target_include_directories(test_retained PRIVATE ${PROJECT_SOURCE_DIR}/firmware_sim)
target_compile_options(test_retained PRIVATE -UNDEBUG)
add_test(NAME test_retained COMMAND test_retained)
# test_adaptive_mimo: the multivariable adaptive model (adaptive.hpp), against batch least squares,
# the SISO Adaptive and the Controller; firmware_sim's Wood-Berry run (firmware_sim/mimo.hpp).
add_executable(test_adaptive_mimo test_adaptive_mimo.cpp)
target_link_libraries(test_adaptive_mimo PRIVATE ipilc)
target_include_directories(test_adaptive_mimo PRIVATE ${PROJECT_SOURCE_DIR}/firmware_sim)
target_compile_options(test_adaptive_mimo PRIVATE -UNDEBUG)
add_test(NAME test_adaptive_mimo COMMAND test_adaptive_mimo)
