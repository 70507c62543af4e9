#pragma once
// Shared by the test files: a scratch directory removed at the end of the test.
#include <unistd.h>

#include <filesystem>
#include <functional>
#include <string>

namespace radar::test {

struct TempDir {
  std::filesystem::path dir;
  explicit TempDir(const std::string& tag = "radar-test") {
    static int counter = 0;
    dir = std::filesystem::temp_directory_path() /
          (tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    std::filesystem::create_directories(dir);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  std::string file(const std::string& name) const { return (dir / name).string(); }
};

// The message of the E that f throws, or a text that no expected message contains.
template <typename E>
std::string thrown_message(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "(nothing of the expected type thrown)";
}

}  // namespace radar::test
