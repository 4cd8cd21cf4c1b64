# firmware_sim: the paper's cases run by the header-only core alone (only a C++ compiler, CMake, Eigen).
# It is written as embedded code: no exceptions, no RTTI, warnings on. IPILC_EMBEDDED=ON makes the
# warnings errors and also compiles every core template, float and double, fixed and dynamic sizes,
# with those flags (ipilc_embedded_check).
set(IPILC_EMBEDDED_FLAGS -fno-exceptions -fno-rtti -Wall -Wextra -Werror)

add_executable(firmware_sim main.cpp)
target_link_libraries(firmware_sim PRIVATE ipilc)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(firmware_sim PRIVATE -fno-exceptions -fno-rtti -Wall -Wextra)
  if(IPILC_EMBEDDED)
    target_compile_options(firmware_sim PRIVATE ${IPILC_EMBEDDED_FLAGS})
    add_library(ipilc_embedded_check OBJECT embedded_check.cpp)
    target_link_libraries(ipilc_embedded_check PRIVATE ipilc)
    target_compile_options(ipilc_embedded_check PRIVATE ${IPILC_EMBEDDED_FLAGS})
  endif()
elseif(IPILC_EMBEDDED)
  message(FATAL_ERROR "IPILC_EMBEDDED needs GCC or Clang (flags ${IPILC_EMBEDDED_FLAGS})")
endif()
