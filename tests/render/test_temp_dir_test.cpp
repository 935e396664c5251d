// testing::temp_dir() (test_configs.h): the render tests leave nothing in TMPDIR.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <sys/stat.h>

#include <gtest/gtest.h>

#include "tests/render/test_configs.h"

namespace wallsync::render {
namespace {

namespace fs = std::filesystem;

constexpr const char* kChildVariable = "WALLSYNC_TEMP_DIR_TEST_CHILD";

// The test program that the next test starts; alone it does nothing.
TEST(TestTempDir, ChildMakesFoldersAndExits) {
  if (std::getenv(kChildVariable) == nullptr) GTEST_SKIP() << "started by the next test";
  const std::string dir = testing::temp_dir();
  std::ofstream(dir + "/tile.png") << "not a picture";
  ASSERT_EQ(::mkdir((dir + "/locked").c_str(), 0755), 0);
  std::ofstream(dir + "/locked/tile.png") << "not a picture";
  ASSERT_EQ(::chmod((dir + "/locked").c_str(), 0555), 0);  // as image_test.cpp leaves one
}

TEST(TestTempDir, ItsFoldersAreRemovedWhenTheTestProgramExits) {
  std::string parent = (fs::temp_directory_path() / "wallsync-temp-dir-test-XXXXXX").string();
  ASSERT_NE(mkdtemp(parent.data()), nullptr);
  // This same program, in a process of its own (a fork of a process with GL
  // threads could hang on exit), with TMPDIR pointing into `parent`.
  const std::string command = "TMPDIR='" + parent + "' " + kChildVariable + "=1 '" +
                              fs::read_symlink("/proc/self/exe").string() +
                              "' --gtest_filter=TestTempDir.ChildMakesFoldersAndExits >/dev/null";
  EXPECT_EQ(std::system(command.c_str()), 0);
  std::string left;
  for (const fs::directory_entry& e : fs::recursive_directory_iterator(parent)) {
    left += e.path().string() + " ";
    if (e.is_directory()) fs::permissions(e.path(), fs::perms::owner_all, fs::perm_options::add);
  }
  EXPECT_EQ(left, "");
  fs::remove_all(parent);
}

}  // namespace
}  // namespace wallsync::render
