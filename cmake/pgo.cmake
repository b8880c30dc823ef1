# Profile-guided optimization of libprism.so (GCC's or Clang's -fprofile-generate
# and -fprofile-use), inside the normal `cmake --build`:
#
#   1. every module is compiled once more per level (the baseline and each of
#      PRISM_HWCAPS_LEVELS) with -fprofile-generate, prism_NAME_pgogen[_LEVEL],
#      and linked into an instrumented libprism.so per level under pgo/;
#   2. a copy of the CLI (pgo/prism) renders scenes in the repository on each
#      instrumented library in turn (cmake/pgo_train.cmake), writing each
#      level's profile to pgo/profile-LEVEL/;
#   3. the real objects (prism_NAME_obj[_LEVEL]: libprism.so, its glibc-hwcaps
#      variants and the static libraries of the tests) are compiled with
#      -fprofile-use of their own level's profile.
#
# The same operations, so the same bits: a profile moves blocks, inlines and
# unrolls, but -ffp-contract=off and the absence of reassociation hold.
# Whitted's scene: about 2% less wall time at one thread (docs/performance.md).
#
# GCC names a .gcda after the object's absolute path, and the instrumented
# objects live in another target's directory: -fprofile-prefix-path strips each
# target's own object directory, so both name CMakeFiles/T.dir/src/M/F.c.o's
# profile src#M#F.c.gcda. The profile is one file to make (pgo/profile.h, empty,
# rewritten by every training run) that every real object includes with
# -include: the compiler's dependency files then rebuild the objects when the
# profile changes, which OBJECT_DEPENDS (a property of the source, shared by the
# instrumented targets) cannot say per target.
#
# Clang keys its profile by function name (and a static function by its
# source's path, the same for both targets) and writes raw profiles, one per
# instrumented library; the training merges them into pgo/profile-LEVEL/
# prism.profdata with the compiler's own llvm-profdata (the format is the
# compiler version's), which the real objects read.
#
# The training runs with --threads 1 (and the profile is read as a serial one,
# -fprofile-reproducible=serial), so the same sources give the same profile
# and the same library. A level whose code this CPU cannot run is not trained:
# it is built without a profile, as with PRISM_PGO=OFF.

set(prism_pgo_clang OFF)
if(CMAKE_C_COMPILER_ID STREQUAL "Clang")
  set(prism_pgo_clang ON)
  # The llvm-profdata beside the compiler (/usr/lib/llvm-N/bin), else llvm-profdata-N.
  get_filename_component(prism_cc_real ${CMAKE_C_COMPILER} REALPATH)
  get_filename_component(prism_cc_dir ${prism_cc_real} DIRECTORY)
  string(REGEX MATCH "^[0-9]+" prism_cc_major ${CMAKE_C_COMPILER_VERSION})
  find_program(PRISM_LLVM_PROFDATA NAMES llvm-profdata llvm-profdata-${prism_cc_major}
               HINTS ${prism_cc_dir} NO_DEFAULT_PATH)
  if(NOT PRISM_LLVM_PROFDATA)
    find_program(PRISM_LLVM_PROFDATA NAMES llvm-profdata-${prism_cc_major})
  endif()
endif()
set(prism_pgo_default OFF)
if(NOT CMAKE_CROSSCOMPILING AND NOT PRISM_SANITIZE AND
   (prism_lto_default OR (prism_pgo_clang AND PRISM_LLVM_PROFDATA)))
  set(prism_pgo_default ON)
endif()
option(PRISM_PGO "Optimize libprism.so with a profile of a training run inside the build (GCC, Clang)"
       ${prism_pgo_default})
if(PRISM_PGO AND NOT CMAKE_C_COMPILER_ID STREQUAL "GNU" AND NOT prism_pgo_clang)
  message(FATAL_ERROR "PRISM_PGO needs GCC or Clang (-fprofile-generate, -fprofile-use)")
endif()
if(PRISM_PGO AND prism_pgo_clang AND NOT PRISM_LLVM_PROFDATA)
  message(FATAL_ERROR "PRISM_PGO with Clang ${CMAKE_C_COMPILER_VERSION} needs its llvm-profdata "
                      "(llvm-${prism_cc_major}), or -DPRISM_PGO=OFF")
endif()
if(PRISM_PGO AND CMAKE_CROSSCOMPILING)
  message(FATAL_ERROR "PRISM_PGO runs the library it builds: not when cross-compiling")
endif()

set(prism_pgo_dir ${CMAKE_BINARY_DIR}/pgo)
set(prism_pgo_stamp ${prism_pgo_dir}/profile.h)
# -fprofile-partial-training: code no training scene runs (spectral, media,
# meshes, the course's rules) keeps its ordinary optimization instead of being
# optimized for size as never executed.
set(prism_pgo_use_flags -fprofile-partial-training -fprofile-reproducible=serial)
# Functions are named in the profile by their number in the file, not by a
# checksum that includes the object's path (a static function's default id),
# which differs between the two targets.
set(prism_pgo_flags --param=profile-func-internal-id=1)
if(prism_pgo_clang)
  # (Clang has neither; what no scene runs it optimizes for size, as cold.)
  set(prism_pgo_use_flags "")
  set(prism_pgo_flags "")
endif()

# The levels trained: the baseline and each level of PRISM_HWCAPS_LEVELS this
# CPU runs (GCC's __builtin_cpu_supports knows the x86-64 level names).
set(prism_pgo_levels "")
if(PRISM_PGO)
  set(prism_pgo_levels base)
  foreach(level ${PRISM_HWCAPS_LEVELS})
    set(src ${CMAKE_BINARY_DIR}/CMakeFiles/prism_pgo_cpu_${level}.c)
    if(prism_pgo_clang) # (Clang's __builtin_cpu_supports knows the features, not the levels)
      set(features "sse4.2" "popcnt" "ssse3")
      if(NOT level STREQUAL "v2")
        list(APPEND features "avx" "avx2" "fma" "bmi" "bmi2")
      endif()
      if(level STREQUAL "v4")
        list(APPEND features "avx512f" "avx512bw" "avx512cd" "avx512dq" "avx512vl")
      endif()
      list(TRANSFORM features REPLACE "(.+)" "__builtin_cpu_supports(\"\\1\")")
      list(JOIN features " && " supported)
      file(WRITE ${src} "int main(void) { __builtin_cpu_init(); return !(${supported}); }\n")
    else()
      file(WRITE ${src} "int main(void) { __builtin_cpu_init(); return !__builtin_cpu_supports(\"x86-64-${level}\"); }\n")
    endif()
    try_run(prism_pgo_run_${level} prism_pgo_compiles_${level} ${CMAKE_BINARY_DIR}/CMakeFiles/prism_pgo_cpu_${level} ${src})
    if(prism_pgo_compiles_${level} AND prism_pgo_run_${level} EQUAL 0)
      list(APPEND prism_pgo_levels ${level})
    else()
      message(STATUS "PGO: this CPU does not run x86-64-${level}: that library is built without a profile")
    endif()
  endforeach()
endif()

# The -march of a level's objects ("" for the baseline).
function(prism_pgo_march out level)
  if(level STREQUAL "base")
    set(${out} "" PARENT_SCOPE)
  else()
    set(${out} -march=x86-64-${level} PARENT_SCOPE)
  endif()
endfunction()

# Called by prism_module: NAME's instrumented object libraries, one per trained
# level, compiled exactly as the real ones (the same sources, so the same
# per-source options; the same external libraries, whose usage requirements
# the module's static dependencies would otherwise bring: linking those
# static libraries would make the profile depend on itself), and the real ones
# told to use the profile.
function(prism_pgo_module name srcs)
  set(externals "")
  foreach(dep ${ARGN})
    if(dep MATCHES "^prism_")
      get_property(dep_externals GLOBAL PROPERTY prism_pgo_externals_${dep})
      list(APPEND externals ${dep_externals})
    else()
      list(APPEND externals ${dep})
    endif()
  endforeach()
  list(REMOVE_DUPLICATES externals)
  set_property(GLOBAL PROPERTY prism_pgo_externals_prism_${name} ${externals})
  set_property(GLOBAL APPEND PROPERTY prism_pgo_all_externals ${externals})
  list(LENGTH srcs n)
  get_property(objects GLOBAL PROPERTY prism_pgo_objects)
  math(EXPR objects "0${objects} + ${n}")
  set_property(GLOBAL PROPERTY prism_pgo_objects ${objects})
  foreach(level ${prism_pgo_levels})
    prism_pgo_march(march ${level})
    if(level STREQUAL "base")
      set(real prism_${name}_obj)
      set(gen prism_${name}_pgogen)
    else()
      set(real prism_${name}_obj_${level})
      set(gen prism_${name}_pgogen_${level})
    endif()
    add_library(${gen} OBJECT ${srcs})
    target_include_directories(${gen} PRIVATE ${CMAKE_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR}/src)
    target_link_libraries(${gen} PRIVATE ${externals})
    # -w: the instrumentation's counters mislead some of GCC's warnings
    # (-Wstringop-overflow); the real objects, the same sources, are warned on.
    if(prism_pgo_clang)
      # -grecord-command-line: the flags in DW_AT_producer, as GCC's, for test_pgo
      target_compile_options(${gen} PRIVATE ${march} -w -fprofile-generate=${prism_pgo_dir}/profile-${level})
      target_compile_options(${real} PRIVATE -fprofile-use=${prism_pgo_dir}/profile-${level}/prism.profdata
        -grecord-command-line -include ${prism_pgo_stamp})
    else()
      target_compile_options(${gen} PRIVATE ${march} ${prism_lto_compile} ${prism_pgo_flags} -w
        -fprofile-generate=${prism_pgo_dir}/profile-${level}
        -fprofile-prefix-path=${CMAKE_CURRENT_BINARY_DIR}/CMakeFiles/${gen}.dir)
      target_compile_options(${real} PRIVATE ${prism_pgo_flags} -fprofile-use=${prism_pgo_dir}/profile-${level}
        -fprofile-prefix-path=${CMAKE_CURRENT_BINARY_DIR}/CMakeFiles/${real}.dir ${prism_pgo_use_flags}
        -include ${prism_pgo_stamp})
    endif()
    add_dependencies(${real} prism_pgo_profile)
  endforeach()
endfunction()

# Called once the library and the CLI are defined: the instrumented libraries,
# the training CLI, the training run, and the profile's flags on the links.
function(prism_pgo_training modules)
  if(NOT PRISM_PGO)
    return()
  endif()
  get_property(externals GLOBAL PROPERTY prism_pgo_all_externals)
  list(REMOVE_DUPLICATES externals)
  set(train_args "")
  set(gen_libs "")
  foreach(level ${prism_pgo_levels})
    prism_pgo_march(march ${level})
    set(objects "")
    foreach(m ${modules})
      if(level STREQUAL "base")
        list(APPEND objects $<TARGET_OBJECTS:prism_${m}_pgogen>)
      else()
        list(APPEND objects $<TARGET_OBJECTS:prism_${m}_pgogen_${level}>)
      endif()
    endforeach()
    # Linked from the fat objects' machine code (no LTO: a link several
    # times faster, and the instrumentation is in the objects already).
    add_library(prism_pgo_lib_${level} SHARED ${objects})
    target_link_libraries(prism_pgo_lib_${level} PRIVATE ${externals} m)
    target_link_options(prism_pgo_lib_${level} PRIVATE -fprofile-generate -Wl,--no-undefined ${march})
    set_target_properties(prism_pgo_lib_${level} PROPERTIES OUTPUT_NAME prism VERSION ${PROJECT_VERSION}
                          SOVERSION ${PROJECT_VERSION_MAJOR} LIBRARY_OUTPUT_DIRECTORY ${prism_pgo_dir}/lib-${level})
    list(APPEND gen_libs prism_pgo_lib_${level})
    list(APPEND train_args -DLIBDIR_${level}=${prism_pgo_dir}/lib-${level} -DPROFILE_${level}=${prism_pgo_dir}/profile-${level})
  endforeach()

  # The CLI once more, linked to the baseline's instrumented library (each
  # training run names its level's directory in LD_LIBRARY_PATH): prism_cli's
  # own sources, definitions and include directories, the MPI stub.
  get_target_property(cli_srcs prism_cli SOURCES)
  get_target_property(cli_defs prism_cli COMPILE_DEFINITIONS)
  get_target_property(cli_incs prism_cli INCLUDE_DIRECTORIES)
  get_target_property(cli_libs prism_cli LINK_LIBRARIES)
  list(TRANSFORM cli_libs REPLACE "^prism$" prism_pgo_lib_base)
  add_executable(prism_pgo_cli ${cli_srcs} ${CMAKE_SOURCE_DIR}/src/cli/mpi_render.c)
  target_compile_definitions(prism_pgo_cli PRIVATE ${cli_defs})
  target_include_directories(prism_pgo_cli PRIVATE ${CMAKE_SOURCE_DIR}/include ${cli_incs})
  target_link_libraries(prism_pgo_cli PRIVATE ${cli_libs})
  set_target_properties(prism_pgo_cli PROPERTIES OUTPUT_NAME prism RUNTIME_OUTPUT_DIRECTORY ${prism_pgo_dir}
                        SKIP_BUILD_RPATH ON)
  add_dependencies(prism_pgo_cli ${gen_libs})

  set(scenes ${CMAKE_SOURCE_DIR}/scenes/whitted.ray ${CMAKE_SOURCE_DIR}/cmake/pgo_train_mesh.ray)
  add_custom_command(OUTPUT ${prism_pgo_stamp}
    COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:prism_pgo_cli> -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
            -DPROFDATA=$<$<BOOL:${prism_pgo_clang}>:${PRISM_LLVM_PROFDATA}>
            -DOUT_DIR=${prism_pgo_dir} -DSTAMP=${prism_pgo_stamp} "-DLEVELS=${prism_pgo_levels}" ${train_args}
            -P ${CMAKE_SOURCE_DIR}/cmake/pgo_train.cmake
    DEPENDS prism_pgo_cli ${gen_libs} ${scenes} ${CMAKE_SOURCE_DIR}/cmake/pgo_train.cmake
    COMMENT "Training libprism.so's profile (${prism_pgo_levels})" VERBATIM)
  add_custom_target(prism_pgo_profile DEPENDS ${prism_pgo_stamp})

  # The LTO links optimize with the profile the objects carry (GCC's; Clang's
  # objects are machine code, optimized with their profile already).
  if(NOT prism_pgo_clang)
    target_link_options(prism PRIVATE ${prism_pgo_flags} -fprofile-use ${prism_pgo_use_flags})
    foreach(level ${prism_pgo_levels})
      if(NOT level STREQUAL "base")
        target_link_options(prism_${level} PRIVATE ${prism_pgo_flags} -fprofile-use ${prism_pgo_use_flags})
      endif()
    endforeach()
  endif()
endfunction()

# ctest test_pgo: each trained level's profile exists for every object and its
# library was compiled with it (cmake/pgo_check.cmake).
function(prism_pgo_test modules)
  get_property(objects GLOBAL PROPERTY prism_pgo_objects)
  set(levels "")
  foreach(level ${prism_pgo_levels})
    set(lib prism_${level})
    if(level STREQUAL "base")
      set(lib prism)
    endif()
    list(APPEND levels -DLIBRARY_${level}=$<TARGET_FILE:${lib}> -DPROFILE_${level}=${prism_pgo_dir}/profile-${level})
  endforeach()
  find_program(PRISM_READELF NAMES readelf REQUIRED)
  add_test(NAME test_pgo COMMAND ${CMAKE_COMMAND} -DREADELF=${PRISM_READELF} -DOBJECTS=${objects}
           -DPROFDATA=$<$<BOOL:${prism_pgo_clang}>:${PRISM_LLVM_PROFDATA}>
           -DBINARY_DIR=${CMAKE_BINARY_DIR} "-DMODULES=${modules}" "-DLEVELS=${prism_pgo_levels}" ${levels}
           -P ${CMAKE_SOURCE_DIR}/cmake/pgo_check.cmake)
endfunction()
