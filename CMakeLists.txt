cmake_minimum_required(VERSION 3.22)
project(nlpid_tuner VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

# Results must be the same bits on every x86-64 worker: no fused multiply-add contraction, no
# fast-math, and the baseline instruction set. The simulation kernel adds an AVX2 build of itself
# that is selected at run time and computes the same operations in the same order.
add_compile_options(-Wall -Wextra -Wno-psabi -ffp-contract=off -fno-fast-math -fno-math-errno)
# GCC 12 warns -Wrestrict inside libstdc++'s char_traits for std::string's operator+ ("w" +
# std::to_string(i)) at -O2, about overlaps that cannot happen (GCC bug 105329, fixed in 13).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-restrict)
endif()

option(TUNER_BUILD_TESTS "Build the unit and integration tests" ON)
option(TUNER_BUILD_BENCHMARKS "Build the Google Benchmark executables" ON)
option(TUNER_BUILD_SERVICE "Build the DDS service (coordinator, worker, tunectl)" ON)

# Sanitizer and fuzzing builds (docs/testing.md), each in a build directory of its own.
# TUNER_SANITIZE: AddressSanitizer and UndefinedBehaviorSanitizer on everything (GCC or clang);
# any undefined behaviour aborts the test that caused it.
option(TUNER_SANITIZE "Build with -fsanitize=address,undefined" OFF)
# TUNER_FUZZ: the libFuzzer targets of tests/fuzz (clang only), the code under ASan and UBSan.
option(TUNER_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
if(TUNER_SANITIZE OR TUNER_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g1)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TUNER_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TUNER_FUZZ needs clang: configure with -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(idl)
add_subdirectory(services/quadsim)
add_subdirectory(services/stability)
add_subdirectory(services/optim)
add_subdirectory(services/stats)
add_subdirectory(services/bench)
add_subdirectory(services/parallel)
add_subdirectory(services/tuning)
add_subdirectory(services/jobspec)
add_subdirectory(services/checkpoint)
add_subdirectory(services/report)
add_subdirectory(services/reproduction)
add_subdirectory(clients)

if(TUNER_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

if(TUNER_BUILD_SERVICE)
  add_subdirectory(services/transport)
  add_subdirectory(services/store)
  add_subdirectory(services/service)
  add_subdirectory(services/cli)
  add_subdirectory(coordinator)
  add_subdirectory(worker)
endif()

# ---- Installation and the Debian package (docs/deploy.md) ------------------------------------
# `cmake --install build [--prefix DIR]` or `cpack` in build/ (a .deb for prefix /usr). Settings
# meant for /etc/tuner are installed as examples under share/nlpid-tuner/etc.
include(GNUInstallDirs)
set(TUNER_SHARE ${CMAKE_INSTALL_DATADIR}/nlpid-tuner)
set(TUNER_DOC ${CMAKE_INSTALL_DATADIR}/doc/nlpid-tuner)
install(TARGETS quadsim_cli tunebench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(TUNER_BUILD_SERVICE)
  install(TARGETS coordinator worker tunectl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(FILES deploy/cyclonedds-loopback.xml deploy/cyclonedds-cluster.xml deploy/cyclonedds-secure.xml
          DESTINATION ${TUNER_SHARE})
  install(PROGRAMS deploy/secure/make-credentials.sh DESTINATION ${TUNER_SHARE}/secure)
  install(FILES deploy/systemd/tuner.env deploy/systemd/worker.env deploy/systemd/coordinator.env
                deploy/systemd/dashboard.env
          DESTINATION ${TUNER_SHARE}/etc)
  install(FILES deploy/systemd/secure/coordinator-secure.conf deploy/systemd/secure/worker-secure.conf
                deploy/systemd/secure/dashboard-secure.conf
          DESTINATION ${TUNER_SHARE}/systemd)
  # The units name their executables by absolute path: written at install time for the prefix in
  # effect then (`--prefix`, or /usr inside the package).
  install(CODE "
    foreach(unit tuner-coordinator.service tuner-worker@.service tuner-dashboard.service)
      file(READ \"${PROJECT_SOURCE_DIR}/deploy/systemd/\${unit}\" text)
      string(REPLACE \"/usr/bin/\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/\" text \"\${text}\")
      string(REPLACE \"/usr/share/\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/\" text \"\${text}\")
      file(MAKE_DIRECTORY \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/lib/systemd/system\")
      file(WRITE \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/lib/systemd/system/\${unit}\" \"\${text}\")
      message(STATUS \"Installing: \$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/lib/systemd/system/\${unit}\")
    endforeach()")
endif()
install(DIRECTORY deploy/jobs deploy/scenarios deploy/params DESTINATION ${TUNER_SHARE})
# The C port of the controller, for a flight controller's build (deploy/controller-c/README.md).
install(FILES deploy/controller-c/nlpid_cascade.h deploy/controller-c/nlpid_cascade.c
              deploy/controller-c/CMakeLists.txt deploy/controller-c/README.md
        DESTINATION ${TUNER_SHARE}/controller-c)
install(FILES README.md DESTINATION ${TUNER_DOC})
install(DIRECTORY docs/ DESTINATION ${TUNER_DOC} FILES_MATCHING PATTERN "*.md" PATTERN "*.svg" PATTERN "data" EXCLUDE)

set(CPACK_PACKAGE_NAME nlpid-tuner)
set(CPACK_PACKAGE_VENDOR "nlpid-tuner")
set(CPACK_PACKAGE_CONTACT "nlpid-tuner maintainers <tuner@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Distributed NLPID quadcopter controller tuning over Cyclone DDS")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# openssl for the credentials script (the DDS Security plugins come with libddsc0debian, which
# the shared-library dependencies name).
set(CPACK_DEBIAN_PACKAGE_DEPENDS "openssl")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${PROJECT_SOURCE_DIR}/deploy/debian/postinst ${PROJECT_SOURCE_DIR}/deploy/debian/prerm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
if(TUNER_BUILD_SERVICE)
  add_subdirectory(services/dashboard)
endif()

# The C reference implementation of the controller (deploy/controller-c).
add_subdirectory(deploy/controller-c)

# The peer-comparison bench (pagmo2, Optuna, this service; tests/bench/peers/run.sh).
option(TUNER_BUILD_PEERS "Build the peer-comparison bench executables (tests/bench/peers)" OFF)
if(TUNER_BUILD_PEERS)
  add_subdirectory(tests/bench/peers)
endif()

if(TUNER_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
