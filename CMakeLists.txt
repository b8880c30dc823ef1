cmake_minimum_required(VERSION 3.18)
project(prism VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
set(CMAKE_C_FLAGS_RELWITHDEBINFO "-O2 -g")
# Clang writes DWARF 5 in forms (strx, addrx) that Debian 12's valgrind 3.19
# cannot read ("unhandled dwarf2 abbrev form"): callgrind and memcheck need
# DWARF 4. Debug information only; the same code.
if(CMAKE_C_COMPILER_ID STREQUAL "Clang")
  string(APPEND CMAKE_C_FLAGS_RELWITHDEBINFO " -gdwarf-4")
  string(APPEND CMAKE_C_FLAGS_DEBUG " -gdwarf-4")
endif()

option(PRISM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PRISM_WERROR "Treat warnings as errors" OFF)
option(PRISM_NATIVE "Tune for this machine (-march=native)" OFF)

# -ffp-contract=off: fused multiply-adds break the watertight triangle tests.
add_compile_options(-Wall -Wextra -fvisibility=hidden -ffp-contract=off)
add_compile_definitions(_POSIX_C_SOURCE=200809L _DEFAULT_SOURCE)
if(PRISM_WERROR)
  add_compile_options(-Werror)
endif()
if(PRISM_NATIVE)
  add_compile_options(-march=native)
endif()
if(PRISM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# libprism.so is optimized across its modules at link time (GCC's LTO): calls
# between modules (the integrator's into the lane kernels, the geometry's
# small functions) are inlined as within one file; the same operations, so
# the same bits (-ffp-contract=off is given to the link too). Whitted's
# scene: -2.5% instructions, about -2% time (docs/performance.md,
# "Link-time optimization (session 15)"). The objects are fat (machine code
# beside the LTO bytecode): the static libraries of the tests and benchmarks
# link them as usual.
set(prism_lto_default OFF)
if(CMAKE_C_COMPILER_ID STREQUAL "GNU" AND NOT PRISM_SANITIZE)
  set(prism_lto_default ON)
endif()
option(PRISM_LTO "Link libprism.so with link-time optimization (GCC)" ${prism_lto_default})
set(prism_lto_compile "")
set(prism_lto_link "")
if(PRISM_LTO)
  set(prism_lto_compile -flto=auto -ffat-lto-objects)
  set(prism_lto_link -flto=auto -ffp-contract=off)
  # Every other link says -fno-lto (GCC's linker plugin would optimize each
  # test's link as well); the driver drops the plugin where -fno-lto appears
  # at all, so libprism's links must not see it.
  add_link_options("$<$<NOT:$<BOOL:$<TARGET_PROPERTY:PRISM_LTO_LINK>>>:-fno-lto>")
endif()

find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
pkg_check_modules(ZLIB REQUIRED IMPORTED_TARGET zlib)
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
find_path(STB_INCLUDE_DIR stb_image.h PATH_SUFFIXES stb REQUIRED)
# Image output beyond PNG: OpenEXR's C library (libopenexr-dev) and libjpeg (libjpeg-dev).
find_package(OpenEXR CONFIG REQUIRED)
find_package(JPEG REQUIRED)

# One static library per module, so that a module and its tests build alone.
# Dependencies point one way: render -> scene -> accel, optics, io -> geometry -> math.
# Each module compiles once, position-independent, into an object library
# (prism_NAME_obj: put a module's private compile settings there); its objects
# make both the internal static library prism_NAME (tests, bench/) and libprism.so.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(PRISM_MODULES "")

# libprism.so is built once more for each x86-64 micro-architecture level in
# PRISM_HWCAPS_LEVELS, into glibc-hwcaps/x86-64-LEVEL/ beside it; the dynamic
# loader takes the best one the CPU runs (glibc-hwcaps, glibc 2.33). Every
# level computes the same bits: -ffp-contract=off holds, and no level allows
# reassociation. Measured in docs/performance.md, "ISA levels (session 12)".
include(CheckCCompilerFlag)
set(prism_hwcaps_default "")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$" AND NOT PRISM_SANITIZE AND NOT PRISM_NATIVE)
  check_c_compiler_flag(-march=x86-64-v4 prism_cc_has_x86_64_v4)
  if(prism_cc_has_x86_64_v4)
    set(prism_hwcaps_default v4)
  endif()
endif()
set(PRISM_HWCAPS_LEVELS "${prism_hwcaps_default}" CACHE STRING
    "x86-64 levels (v2, v3, v4) to build libprism.so for as well, as glibc-hwcaps variants")

# Profile-guided optimization of both kinds of libprism.so (PRISM_PGO, on by
# default where PRISM_LTO is, not when cross-compiling): cmake/pgo.cmake.
include(${CMAKE_SOURCE_DIR}/cmake/pgo.cmake)

function(prism_module name)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/${name}/*.c)
  add_library(prism_${name}_obj OBJECT ${srcs})
  target_include_directories(prism_${name}_obj PRIVATE ${CMAKE_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR}/src)
  target_link_libraries(prism_${name}_obj PRIVATE ${ARGN})
  target_compile_options(prism_${name}_obj PRIVATE ${prism_lto_compile})
  foreach(level ${PRISM_HWCAPS_LEVELS})
    add_library(prism_${name}_obj_${level} OBJECT ${srcs})
    target_include_directories(prism_${name}_obj_${level} PRIVATE ${CMAKE_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR}/src)
    target_link_libraries(prism_${name}_obj_${level} PRIVATE ${ARGN})
    target_compile_options(prism_${name}_obj_${level} PRIVATE -march=x86-64-${level} ${prism_lto_compile})
  endforeach()
  add_library(prism_${name} STATIC $<TARGET_OBJECTS:prism_${name}_obj>)
  target_include_directories(prism_${name} PUBLIC ${CMAKE_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR}/src)
  target_link_libraries(prism_${name} PUBLIC ${ARGN} m)
  if(PRISM_PGO)
    prism_pgo_module(${name} "${srcs}" ${ARGN})
  endif()
  set(PRISM_MODULES ${PRISM_MODULES} ${name} PARENT_SCOPE)
endfunction()

prism_module(base Threads::Threads)
prism_module(math prism_base)
prism_module(geometry prism_math)
prism_module(optics prism_math)
prism_module(accel prism_geometry Threads::Threads)
# The AVX-512 compilation of the single-ray kernel runs only on AVX-512 CPUs:
# tuned for one (same instructions' results, bit for bit), diffuse rays 1.5-3.5%
# faster than with the generic tuning (bench/README.md, session 4).
set_source_files_properties(${CMAKE_SOURCE_DIR}/src/accel/mesh_bvh_traverse_avx512.c
                            ${CMAKE_SOURCE_DIR}/src/accel/mesh_bvh_stream_closest_avx512.c PROPERTIES
                            COMPILE_OPTIONS -mtune=icelake-server)
prism_module(io prism_base PkgConfig::PNG PkgConfig::ZLIB OpenEXR::OpenEXRCore JPEG::JPEG)
foreach(t prism_io_obj ${PRISM_HWCAPS_LEVELS})
  if(NOT t STREQUAL prism_io_obj)
    set(t prism_io_obj_${t})
  endif()
  target_include_directories(${t} PRIVATE ${STB_INCLUDE_DIR})
endforeach()
foreach(level ${prism_pgo_levels})
  if(level STREQUAL "base")
    target_include_directories(prism_io_pgogen PRIVATE ${STB_INCLUDE_DIR})
  else()
    target_include_directories(prism_io_pgogen_${level} PRIVATE ${STB_INCLUDE_DIR})
  endif()
endforeach()
prism_module(scene prism_accel prism_optics prism_io)
prism_module(render prism_scene Threads::Threads)
# The packets' closest hits and shadows and the waves' shading at -O3 (the same
# operations, -ffp-contract=off holds: the same bits); measured in
# docs/performance.md, "Whitted's scene: hits as arrays (session 7)" and
# "(session 8)" (the lane kernels, the pixel sample and the frame) and
# "Shadow rays (session 9)" (the shadows ahead and their lanes), "Course
# scenes: mesh hits in lanes (session 11)" (the course lanes).
set_source_files_properties(${CMAKE_SOURCE_DIR}/src/render/scene_trace_packet.c
                            ${CMAKE_SOURCE_DIR}/src/render/scene_shadow_packet.c
                            ${CMAKE_SOURCE_DIR}/src/render/whitted_waves.c
                            ${CMAKE_SOURCE_DIR}/src/render/whitted_lanes.c
                            ${CMAKE_SOURCE_DIR}/src/render/course_lanes.c
                            ${CMAKE_SOURCE_DIR}/src/render/scene_packet_avx2.c
                            ${CMAKE_SOURCE_DIR}/src/render/scene_packet_avx512.c
                            ${CMAKE_SOURCE_DIR}/src/render/scene_packet_sse2.c
                            ${CMAKE_SOURCE_DIR}/src/render/shadow_lanes_avx2.c
                            ${CMAKE_SOURCE_DIR}/src/render/shadow_lanes_sse2.c
                            ${CMAKE_SOURCE_DIR}/src/render/whitted_shadows.c
                            ${CMAKE_SOURCE_DIR}/src/render/pixel_sample.c
                            ${CMAKE_SOURCE_DIR}/src/render/render.c PROPERTIES
                            COMPILE_OPTIONS $<$<CONFIG:RelWithDebInfo,Release>:-O3>)

# libprism.so: every module's objects; only what include/prism.h marks
# PRISM_API is exported (-fvisibility=hidden above). Linking the static
# libraries as well brings their external dependencies (libpng, pthreads,
# libm) without adding any object twice.
include(GNUInstallDirs)
set(prism_objects "")
foreach(m ${PRISM_MODULES})
  list(APPEND prism_objects $<TARGET_OBJECTS:prism_${m}_obj>)
endforeach()
add_library(prism SHARED ${prism_objects})
foreach(m ${PRISM_MODULES})
  target_link_libraries(prism PRIVATE prism_${m})
endforeach()
target_include_directories(prism PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
                                        $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(prism PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
                                       PUBLIC_HEADER ${CMAKE_SOURCE_DIR}/include/prism.h)
if(NOT PRISM_SANITIZE) # the sanitizers' runtime comes with the executable
  target_link_options(prism PRIVATE -Wl,--no-undefined)
endif()
target_link_options(prism PRIVATE ${prism_lto_link})
set_target_properties(prism PROPERTIES PRISM_LTO_LINK ON)
foreach(level ${PRISM_HWCAPS_LEVELS})
  set(level_objects "")
  foreach(m ${PRISM_MODULES})
    list(APPEND level_objects $<TARGET_OBJECTS:prism_${m}_obj_${level}>)
  endforeach()
  add_library(prism_${level} SHARED ${level_objects})
  foreach(m ${PRISM_MODULES})
    target_link_libraries(prism_${level} PRIVATE prism_${m})
  endforeach()
  set_target_properties(prism_${level} PROPERTIES OUTPUT_NAME prism VERSION ${PROJECT_VERSION}
                        SOVERSION ${PROJECT_VERSION_MAJOR}
                        LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/glibc-hwcaps/x86-64-${level})
  target_link_options(prism_${level} PRIVATE -Wl,--no-undefined ${prism_lto_link} -march=x86-64-${level})
  set_target_properties(prism_${level} PROPERTIES PRISM_LTO_LINK ON)
  install(TARGETS prism_${level} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/glibc-hwcaps/x86-64-${level}
          NAMELINK_SKIP)
endforeach()

# The command-line client: sees include/prism.h only (and its own src/cli
# files) and links libprism.so like any other program.
file(GLOB cli_srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/cli/*.c)
list(FILTER cli_srcs EXCLUDE REGEX "/src/cli/mpi_(render|loader)\\.c$") # chosen in the MPI block below
add_executable(prism_cli ${cli_srcs})
# One RUNPATH for the build tree and the installed tree: $ORIGIN finds the
# library beside build/prism, $ORIGIN/../lib the installed one. (CMake's
# build-tree RUNPATH would end in an empty entry, kept for editing it at
# install time; the loader reads an empty entry as the current directory.)
set_target_properties(prism_cli PROPERTIES OUTPUT_NAME prism BUILD_WITH_INSTALL_RPATH ON
                      INSTALL_RPATH "$ORIGIN:$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
target_link_libraries(prism_cli PRIVATE prism m)
foreach(level ${PRISM_HWCAPS_LEVELS})
  add_dependencies(prism_cli prism_${level})
endforeach()

# The inspector (prism trace-pixel, prism serve): cJSON, libmicrohttpd, the page
# compiled in, three.js read from Debian's libjs-three at run time.
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(MHD REQUIRED IMPORTED_TARGET libmicrohttpd)
set(PRISM_THREE_DIR /usr/share/javascript/three CACHE PATH "libjs-three's directory (three.js for prism serve)")
file(GLOB web_files CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/cli/web/*.html ${CMAKE_SOURCE_DIR}/src/cli/web/*.js
     ${CMAKE_SOURCE_DIR}/src/cli/web/*.css)
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/web_assets.c
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_BINARY_DIR}/web_assets.c "-DFILES=${web_files}"
          -P ${CMAKE_SOURCE_DIR}/src/cli/web/embed.cmake
  DEPENDS ${web_files} ${CMAKE_SOURCE_DIR}/src/cli/web/embed.cmake VERBATIM)
target_sources(prism_cli PRIVATE ${CMAKE_BINARY_DIR}/web_assets.c)
target_include_directories(prism_cli PRIVATE ${CMAKE_SOURCE_DIR}/src/cli)
target_compile_definitions(prism_cli PRIVATE PRISM_THREE_DIR="${PRISM_THREE_DIR}")
# libmicrohttpd is opened by `prism serve` (src/cli/mhd_runtime.c), not linked:
# with its GnuTLS stack it cost every run ~4 ms of start-up.
find_library(PRISM_MHD_LIBRARY NAMES microhttpd HINTS ${MHD_LIBRARY_DIRS} REQUIRED)
get_filename_component(prism_mhd_real ${PRISM_MHD_LIBRARY} REALPATH)
get_filename_component(prism_mhd_name ${prism_mhd_real} NAME)
string(REGEX REPLACE "^(.*\\.so\\.[0-9]+).*$" "\\1" PRISM_MHD_SONAME ${prism_mhd_name})
target_compile_definitions(prism_cli PRIVATE PRISM_MHD_SONAME="${PRISM_MHD_SONAME}")
target_include_directories(prism_cli PRIVATE ${MHD_INCLUDE_DIRS})
target_link_libraries(prism_cli PRIVATE PkgConfig::CJSON ${CMAKE_DL_LIBS})
# PRISM_PGO: the instrumented libraries, a copy of the CLI on them and the
# training run (cmake/pgo.cmake).
prism_pgo_training("${PRISM_MODULES}")

# cmake --install: bin/prism, lib/libprism.so*, include/prism.h, lib/pkgconfig/prism.pc,
# share/man/man1/prism.1.
# prism.pc finds the prefix from its own place, so an installed tree can move.
file(RELATIVE_PATH PRISM_PC_PREFIX ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
configure_file(${CMAKE_SOURCE_DIR}/prism.pc.in ${CMAKE_BINARY_DIR}/prism.pc @ONLY)
install(TARGETS prism prism_cli
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        PUBLIC_HEADER DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${CMAKE_BINARY_DIR}/prism.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
install(FILES ${CMAKE_SOURCE_DIR}/docs/prism.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)

# Tests: tests/<module>/test_*.c, one executable and one ctest target each,
# linked against that module's library. tests/cli/ links everything and is told
# where the binary is. Tests that read ../shared get PRISM_SHARED_DIR.
enable_testing()
get_filename_component(PRISM_SHARED_DIR ${CMAKE_SOURCE_DIR}/../shared ABSOLUTE)
# Under the sanitizers every test runs several times slower (test_sbt_reference,
# the course scenes at 512 wide, takes over 600 s of CPU there): a longer limit.
if(PRISM_SANITIZE)
  set(prism_test_timeout 2400)
else()
  set(prism_test_timeout 900)
endif()
file(GLOB test_dirs LIST_DIRECTORIES true ${CMAKE_SOURCE_DIR}/tests/*)
foreach(dir ${test_dirs})
  if(IS_DIRECTORY ${dir})
    get_filename_component(module ${dir} NAME)
    if(module STREQUAL "cli")
      set(lib prism_render)
    elseif(TARGET prism_${module})
      set(lib prism_${module})
    else()
      continue()
    endif()
    file(GLOB tests CONFIGURE_DEPENDS ${dir}/test_*.c)
    foreach(t ${tests})
      get_filename_component(tname ${t} NAME_WE)
      add_executable(${tname} ${t})
      target_link_libraries(${tname} PRIVATE ${lib} PkgConfig::CMOCKA)
      target_include_directories(${tname} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
      target_compile_definitions(${tname} PRIVATE
        PRISM_SHARED_DIR="${PRISM_SHARED_DIR}"
        PRISM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
        PRISM_BIN="$<TARGET_FILE:prism_cli>")
      if(module STREQUAL "cli")
        add_dependencies(${tname} prism_cli)
      endif()
      add_test(NAME ${tname} COMMAND ${tname})
      set_tests_properties(${tname} PROPERTIES TIMEOUT ${prism_test_timeout})
    endforeach()
  endif()
endforeach()

# The installed copy: cmake --install into a temporary prefix, examples/render.c
# built against it with pkg-config only (tests/install/install_test.sh).
set(prism_example_flags "")
if(PRISM_SANITIZE)
  set(prism_example_flags "-fsanitize=address,undefined")
endif()
add_test(NAME test_install COMMAND sh ${CMAKE_SOURCE_DIR}/tests/install/install_test.sh
         ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR} ${CMAKE_C_COMPILER} "${prism_example_flags}")
set_tests_properties(test_install PROPERTIES TIMEOUT 300)
# PRISM_PGO: the profile is there and the libraries were compiled with it.
if(PRISM_PGO)
  prism_pgo_test("${PRISM_MODULES}")
endif()

foreach(t test_trace_pixel test_info)
  if(TARGET ${t})
    target_link_libraries(${t} PRIVATE PkgConfig::CJSON)
  endif()
endforeach()

# The inspector's page in headless Chromium (skips, status 77, without it).
find_program(PRISM_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(PRISM_SYSTEM_PYTHON python3)
add_test(NAME test_inspector_browser
  COMMAND ${PRISM_SYSTEM_PYTHON} ${CMAKE_SOURCE_DIR}/tests/web/test_inspector_browser.py $<TARGET_FILE:prism_cli>
          ${CMAKE_SOURCE_DIR}/scenes/whitted.ray ${CMAKE_BINARY_DIR}/test-artifacts)
set_tests_properties(test_inspector_browser PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# test_cancel again under ThreadSanitizer (its own objects of every library
# source, -fsanitize=thread), where the compiler has it and the build is not
# already sanitized (ASan and TSan do not mix): the cancel flag must show no race.
if(NOT PRISM_SANITIZE)
  include(CheckCSourceCompiles)
  set(CMAKE_REQUIRED_FLAGS "-fsanitize=thread")
  set(CMAKE_REQUIRED_LINK_OPTIONS "-fsanitize=thread")
  check_c_source_compiles("int main(void) { return 0; }" PRISM_HAVE_TSAN)
  unset(CMAKE_REQUIRED_FLAGS)
  unset(CMAKE_REQUIRED_LINK_OPTIONS)
  if(PRISM_HAVE_TSAN)
    file(GLOB tsan_srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*/*.c)
    list(FILTER tsan_srcs EXCLUDE REGEX "/src/cli/")
    add_executable(test_cancel_tsan ${CMAKE_SOURCE_DIR}/tests/render/test_cancel.c ${tsan_srcs})
    target_include_directories(test_cancel_tsan PRIVATE ${CMAKE_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR}/src
                               ${CMAKE_SOURCE_DIR}/tests ${STB_INCLUDE_DIR})
    target_compile_options(test_cancel_tsan PRIVATE -fsanitize=thread -g -O1)
    target_link_options(test_cancel_tsan PRIVATE -fsanitize=thread)
    target_link_libraries(test_cancel_tsan PRIVATE PkgConfig::PNG OpenEXR::OpenEXRCore JPEG::JPEG PkgConfig::CMOCKA
                          Threads::Threads m)
    add_test(NAME test_cancel_tsan COMMAND test_cancel_tsan)
    set_tests_properties(test_cancel_tsan PROPERTIES ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1 exitcode=66"
                         TIMEOUT 300)
  endif()
endif()

# MPI (issue 7): `mpirun -np N prism render ...`; without MPI the stub explains how to get it.
# The front end (mpi_render.c) is the module prism-mpi.so, which the CLI opens
# only under a launcher (mpi_loader.c): linking Open MPI cost every run ~2.5 ms.
# It calls back into the executable for region_write (merge.c), exported for it.
find_package(MPI COMPONENTS C)
if(MPI_C_FOUND)
  add_library(prism_mpi MODULE ${CMAKE_SOURCE_DIR}/src/cli/mpi_render.c)
  set_target_properties(prism_mpi PROPERTIES PREFIX "" OUTPUT_NAME prism-mpi
                        LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  target_compile_definitions(prism_mpi PRIVATE PRISM_HAVE_MPI=1)
  target_compile_options(prism_mpi PRIVATE -fvisibility=default)
  target_include_directories(prism_mpi PRIVATE ${CMAKE_SOURCE_DIR}/src/cli)
  target_link_libraries(prism_mpi PRIVATE prism MPI::MPI_C Threads::Threads)
  file(RELATIVE_PATH prism_mpi_rel ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/prism/prism-mpi.so)
  target_sources(prism_cli PRIVATE ${CMAKE_SOURCE_DIR}/src/cli/mpi_loader.c)
  target_compile_definitions(prism_cli PRIVATE PRISM_MPI_MODULE_REL="${prism_mpi_rel}")
  set_source_files_properties(${CMAKE_SOURCE_DIR}/src/cli/merge.c PROPERTIES COMPILE_OPTIONS -fvisibility=default)
  target_link_options(prism_cli PRIVATE -Wl,--export-dynamic-symbol=region_write
                      -Wl,--export-dynamic-symbol=region_is_set)
  add_dependencies(prism_cli prism_mpi)
  install(TARGETS prism_mpi LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/prism)
  if(TARGET test_mpi)
    target_compile_definitions(test_mpi PRIVATE PRISM_HAVE_MPI=1)
  endif()
else()
  target_sources(prism_cli PRIVATE ${CMAKE_SOURCE_DIR}/src/cli/mpi_render.c)
endif()
