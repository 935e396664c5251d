// A fresh folder under TMPDIR for one test, removed when the test program
// ends (a failed test's folder too: its messages name the files it read).
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

namespace wallsync::node::testing {

inline std::string temp_dir(const char* prefix) {
  static std::vector<std::string> made;
  static const bool once = [] {
    std::atexit([] {
      std::error_code ec;
      for (const std::string& d : made) std::filesystem::remove_all(d, ec);
    });
    return true;
  }();
  (void)once;
  std::string tmpl = (std::filesystem::temp_directory_path() / (std::string(prefix) + "-XXXXXX")).string();
  if (mkdtemp(tmpl.data()) == nullptr) std::abort();
  made.push_back(tmpl);
  return tmpl;
}

}  // namespace wallsync::node::testing
