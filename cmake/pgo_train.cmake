# pgo_train.cmake - the training run of libprism.so's profile (cmake/pgo.cmake):
#   cmake -DCLI=pgo/prism -DSOURCE_DIR=... -DOUT_DIR=pgo -DSTAMP=pgo/profile.h
#         "-DLEVELS=base;v4" -DLIBDIR_base=DIR -DPROFILE_base=DIR ... -P pgo_train.cmake
# For each level: its profile directory emptied (libgcov adds to the counts it
# finds), then the CLI run on that level's instrumented library alone
# (LD_LIBRARY_PATH) over scenes in the repository only (a clean clone has no
# ../shared), one thread, so that the profile is the same every time. Then
# STAMP rewritten: every real object depends on it.
cmake_minimum_required(VERSION 3.18)

# Whitted's scene (the benchmark's scene, another camera) at a small size,
# the built-in default scene, and a course-format mesh scene at --compat
# (pgo_train_mesh.ray: without it the mesh and course paths were cold in the
# profile, and course mesh scenes 2-10% slower than without PGO): about 1.5 s
# for both levels.
set(run_whitted render ${SOURCE_DIR}/scenes/whitted.ray --width 320 --height 240 --spp 9 --depth 5
    -o ${OUT_DIR}/train-whitted.png)
set(run_default render --width 160 --height 120 -o ${OUT_DIR}/train-default.png)
set(run_mesh render ${SOURCE_DIR}/cmake/pgo_train_mesh.ray --compat --depth 5 --width 256
    -o ${OUT_DIR}/train-mesh.png)

foreach(level ${LEVELS})
  set(libdir ${LIBDIR_${level}})
  set(profile ${PROFILE_${level}})
  file(REMOVE_RECURSE ${profile})
  foreach(run run_whitted run_default run_mesh)
    string(REPLACE ";" " " shown "${${run}}")
    execute_process(COMMAND ${CMAKE_COMMAND} -E env LD_LIBRARY_PATH=${libdir} ${CLI} ${${run}} --threads 1 --quiet
                    RESULT_VARIABLE rc)
    if(NOT rc EQUAL 0)
      message(FATAL_ERROR "PGO training (${level}): prism ${shown} failed: ${rc}")
    endif()
  endforeach()
  if(PROFDATA) # (Clang: the raw profiles of the runs merged into the one its objects read)
    file(GLOB raw ${profile}/*.profraw)
    list(LENGTH raw count)
    if(count EQUAL 0)
      message(FATAL_ERROR "PGO training (${level}): no profile written in ${profile}")
    endif()
    execute_process(COMMAND ${PROFDATA} merge -o ${profile}/prism.profdata ${raw} RESULT_VARIABLE rc)
    if(NOT rc EQUAL 0)
      message(FATAL_ERROR "PGO training (${level}): ${PROFDATA} merge failed: ${rc}")
    endif()
  else()
    file(GLOB_RECURSE gcda ${profile}/*.gcda)
    list(LENGTH gcda count)
    if(count EQUAL 0)
      message(FATAL_ERROR "PGO training (${level}): no profile written in ${profile}")
    endif()
  endif()
endforeach()
file(WRITE ${STAMP} "/* Rewritten by each PGO training run (cmake/pgo_train.cmake): libprism's\n"
                    "   objects include it, so that they are compiled again with a new profile. */\n")
