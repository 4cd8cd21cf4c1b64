# Eigen 3.4 for ipilc, looked up the same way by ipilc's own build (CMakeLists.txt) and by a consumer
# of the installed package (ipilcConfig.cmake, which installs this file beside it).
#
# ipilc_find_eigen([<extra prefix>...]) looks first in cmeel-eigen's prefix, <p>/cmeel.prefix, for
# each <p> on CMAKE_PREFIX_PATH and each extra prefix given (pip puts the build environment's
# site-packages on CMAKE_PREFIX_PATH; pip's cmeel-eigen installs into <site-packages>/cmeel.prefix),
# then where CMake usually looks (Debian's libeigen3-dev: /usr/share/eigen3/cmake). It sets
# Eigen3_FOUND and Eigen3_DIR and, when nothing fits, ipilc_eigen_message: one paragraph saying what
# was looked at and both ways to get Eigen.
macro(ipilc_find_eigen)
  set(_ipilc_eigen_hints)
  foreach(_ipilc_p IN LISTS CMAKE_PREFIX_PATH ITEMS ${ARGN})
    list(APPEND _ipilc_eigen_hints "${_ipilc_p}/cmeel.prefix")
  endforeach()
  find_package(Eigen3 3.4 CONFIG QUIET HINTS ${_ipilc_eigen_hints})
  if(Eigen3_FOUND)
    unset(ipilc_eigen_message)
  else()
    set(_ipilc_eigen_seen "none found")
    if(Eigen3_CONSIDERED_VERSIONS)
      set(_ipilc_eigen_seen "found only version(s) ${Eigen3_CONSIDERED_VERSIONS} in ${Eigen3_CONSIDERED_CONFIGS}")
    endif()
    string(CONCAT ipilc_eigen_message
      "ipilc needs Eigen 3.4 (headers only) and ${_ipilc_eigen_seen}. Get it either from PyPI: "
      "`pip install cmeel-eigen`, then give CMake that site-packages: -DCMAKE_PREFIX_PATH=\"$(python -c "
      "'import sysconfig; print(sysconfig.get_paths()[\"purelib\"])')\" (ipilc's own top-level build "
      "also looks in the site-packages of the Python it finds, and the package of a pip-installed ipilc "
      "beside itself); or from the system: `apt-get install libeigen3-dev` (3.4 from Debian 12 and "
      "Ubuntu 22.04 on). Any other Eigen 3.4: -DEigen3_DIR=<the folder holding Eigen3Config.cmake>.")
  endif()
endmacro()
