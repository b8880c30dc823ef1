# pgo_check.cmake - ctest test_pgo (PRISM_PGO=ON): the profile-guided build did
# not silently stop being one.
#   cmake -DREADELF=readelf -DOBJECTS=N -DBINARY_DIR=build "-DMODULES=base;math;..."
#         "-DLEVELS=base;v4" -DLIBRARY_base=FILE -DPROFILE_base=DIR ... -P pgo_check.cmake
# For each trained level:
#   - its profile holds one .gcda for each of the library's N objects, none
#     empty (the training ran every object's level, and the names the
#     instrumented objects wrote are the ones the real objects read: a wrong
#     -fprofile-prefix-path writes other names); with Clang (-DPROFDATA=its
#     llvm-profdata) one prism.profdata that llvm-profdata reads, of over a
#     hundred functions;
#   - each of that level's real objects was compiled with -fprofile-use of
#     that level's own profile, and its library linked with -fprofile-use, as
#     their debug information's DW_AT_producer records;
#   - the objects where the training spends its time have hot code (.text.hot):
#     GCC found their profile and used it.
# Whether the profile matched the sources is the build's business: GCC warns
# (-Wmissing-profile, -Wcoverage-mismatch), and the build must have no warnings.
cmake_minimum_required(VERSION 3.18)

foreach(level ${LEVELS})
  set(library ${LIBRARY_${level}})
  set(profile ${PROFILE_${level}})
  if(PROFDATA) # (Clang: one merged profile, which names the functions the training ran)
    set(gcda ${profile}/prism.profdata)
    set(count 1)
    execute_process(COMMAND ${PROFDATA} show ${gcda} OUTPUT_VARIABLE shown RESULT_VARIABLE rc ERROR_QUIET)
    string(REGEX MATCH "Total functions: ([0-9]+)" m "${shown}")
    if(NOT rc EQUAL 0 OR NOT CMAKE_MATCH_1 GREATER 100)
      message(FATAL_ERROR "${level}: ${gcda} is no profile of the training (${PROFDATA} show: ${rc}, ${m})")
    endif()
  else()
    file(GLOB gcda ${profile}/*.gcda)
    list(LENGTH gcda count)
    if(NOT count EQUAL OBJECTS)
      message(FATAL_ERROR "${level}: ${count} profile files in ${profile}, not one for each of the ${OBJECTS} objects")
    endif()
  endif()
  foreach(f ${gcda})
    file(SIZE ${f} size)
    if(size EQUAL 0)
      message(FATAL_ERROR "${level}: ${f} is empty")
    endif()
  endforeach()
  # The real objects (CMakeFiles/prism_MODULE_obj[_LEVEL].dir), each.
  set(suffix "")
  if(NOT level STREQUAL "base")
    set(suffix _${level})
  endif()
  set(objects "")
  foreach(m ${MODULES})
    file(GLOB_RECURSE o ${BINARY_DIR}/CMakeFiles/prism_${m}_obj${suffix}.dir/*.o)
    list(APPEND objects ${o})
  endforeach()
  list(LENGTH objects count_o)
  if(NOT count_o EQUAL OBJECTS)
    message(FATAL_ERROR "${level}: ${count_o} objects found, not ${OBJECTS}")
  endif()
  foreach(f ${objects} ${library})
    execute_process(COMMAND ${READELF} --debug-dump=info --dwarf-depth=1 ${f} OUTPUT_VARIABLE info RESULT_VARIABLE rc
                    ERROR_QUIET)
    string(REGEX MATCH "DW_AT_producer[^\n]*" producer "${info}")
    if(NOT rc EQUAL 0 OR NOT producer)
      message(FATAL_ERROR "${level}: ${READELF} found no producer in ${f}")
    endif()
    # GCC's library units are the link's (GNU GIMPLE): -fprofile-use without
    # a directory, the profile being in the objects' bytecode. Clang's are
    # the objects'.
    set(want "-fprofile-use=${profile} ")
    if(PROFDATA)
      set(want "-fprofile-use=${profile}/prism.profdata ")
    elseif(f STREQUAL library)
      set(want " -fprofile-use ")
    endif()
    string(FIND "${producer}" "${want}" at)
    if(at EQUAL -1)
      message(FATAL_ERROR "${level}: ${f} was not compiled with ${want}: ${producer}")
    endif()
  endforeach()
  # The profile was found and used: the compiler puts the functions it says
  # are hot in .text.hot (Clang: .text.hot.), which it has no other reason to
  # do here (no hot attributes).
  foreach(hot render/render.c render/scene_trace_packet.c render/whitted_waves.c)
    set(o ${BINARY_DIR}/CMakeFiles/prism_render_obj${suffix}.dir/src/${hot}.o)
    execute_process(COMMAND ${READELF} -SW ${o} OUTPUT_VARIABLE sections RESULT_VARIABLE rc ERROR_QUIET)
    string(REGEX MATCH " \\.text\\.hot\\.? " at "${sections}")
    if(NOT rc EQUAL 0 OR NOT at)
      message(FATAL_ERROR "${level}: ${o} has no .text.hot: compiled without its profile")
    endif()
  endforeach()
  message(STATUS "${level}: ${count} profile files, ${count_o} objects and ${library} compiled with them")
endforeach()
