# One gtest binary per folder (STYLE.md point 12); a folder joins once it has tests.
foreach(dir config sync master node render integration fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
