# The decoder's fuzz entry over a fixed, seeded corpus: runs in every build.
add_executable(fuzz_test protocol_fuzz_test.cpp protocol_fuzz_entry.cpp)
target_link_libraries(fuzz_test PRIVATE wallsync_sync GTest::gtest_main)
gtest_discover_tests(fuzz_test)

# The libFuzzer target. The decoder is compiled into it directly so that it is
# instrumented; only headers of config/ are needed.
if(CMAKE_CXX_COMPILER_ID MATCHES Clang)
  add_executable(fuzz_protocol fuzz_protocol.cpp protocol_fuzz_entry.cpp
                 ${PROJECT_SOURCE_DIR}/sync/protocol.cpp)
  target_include_directories(fuzz_protocol PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(fuzz_protocol PRIVATE glm::glm)
  target_compile_options(fuzz_protocol PRIVATE -g -fsanitize=fuzzer,address,undefined
                         -fno-sanitize-recover=all)
  target_link_options(fuzz_protocol PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
