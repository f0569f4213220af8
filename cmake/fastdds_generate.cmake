# SPDX-License-Identifier: Apache-2.0
# fastdds_generate(TARGET IDLS a.idl b.idl [INCLUDE_DIRS dir ...]): one fastddsgen run for all
# the IDL files (it regenerates included files too, so separate runs would race under -j), into
# the build tree, as a static library. Nothing generated is committed.
find_program(FASTDDSGEN_EXECUTABLE fastddsgen REQUIRED)

function(fastdds_generate target)
  cmake_parse_arguments(ARG "" "" "IDLS;INCLUDE_DIRS" ${ARGN})
  set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/${target}_gen)
  set(include_flags)
  foreach(dir ${ARG_INCLUDE_DIRS})
    list(APPEND include_flags -I ${dir})
  endforeach()
  set(outputs)
  set(idls)
  foreach(idl ${ARG_IDLS})
    get_filename_component(path ${idl} ABSOLUTE)
    get_filename_component(name ${idl} NAME_WE)
    list(APPEND idls ${path})
    list(APPEND outputs ${gen_dir}/${name}.cxx ${gen_dir}/${name}.h
                        ${gen_dir}/${name}PubSubTypes.cxx ${gen_dir}/${name}PubSubTypes.h)
  endforeach()
  # -replace: without it fastddsgen keeps stale files; -d needs an existing directory.
  add_custom_command(OUTPUT ${outputs}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
    COMMAND ${FASTDDSGEN_EXECUTABLE} -replace -cs ${include_flags} -d ${gen_dir} ${idls}
    DEPENDS ${idls}
    COMMENT "fastddsgen ${ARG_IDLS}"
    VERBATIM)
  add_library(${target} STATIC ${outputs})
  target_include_directories(${target} SYSTEM PUBLIC ${gen_dir})
  target_link_libraries(${target} PUBLIC fastrtps fastcdr)
  target_compile_options(${target} PRIVATE -w)  # generated code is not warning-clean
endfunction()
